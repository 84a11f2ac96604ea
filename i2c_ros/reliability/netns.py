"""Two "hosts" on this machine: two Linux network namespaces joined by a veth pair.

:class:`TwoHosts` creates ``i2c-a-<tag>`` and ``i2c-b-<tag>`` (loopback up, the veth ends
``10.231.<n>.1/24`` and ``.2/24``, a multicast route so that DDS discovery's multicast
finds the other side) and removes both on exit (which removes the veth pair too). On the
``a`` side it shapes the link: packet loss with an nftables rule ``numgen random mod 100 <
N drop`` on the veth end's input and output (so each direction loses ``N`` %), and a
``tbf`` rate limit. ``tc``'s ``netem`` (added delay) is not in every kernel;
:func:`netem_available` says whether it is. Needs root and iproute2; :func:`ensure_nft`
installs Debian's ``nftables`` when ``nft`` is missing. No ROS here.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence

LOSS_TABLE = 'i2c_ros_loss'


class NetError(RuntimeError):
    """A namespace, link or shaping command failed (its stderr in the message)."""


def run(args: Sequence[str], check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run a command; raise :class:`NetError` with its first error line when it fails."""
    done = subprocess.run(list(args), capture_output=True, text=True, timeout=60)
    if check and done.returncode != 0:
        line = (done.stderr or done.stdout).strip().splitlines()
        raise NetError(f"{' '.join(args)}: {line[0] if line else f'exit {done.returncode}'}")
    return done


def missing_requirement() -> str | None:
    """Why network namespaces cannot be made here (not root, no ``ip``), else ``None``."""
    if os.geteuid() != 0:
        return 'not root (network namespaces need CAP_NET_ADMIN)'
    if shutil.which('ip') is None:
        return 'no ip command (iproute2)'
    return None


def ensure_nft() -> tuple[str | None, str]:
    """The ``nft`` program, installing ``nftables`` with apt-get if needed; and what was done."""
    found = shutil.which('nft')
    if found:
        return found, 'nft present'
    if shutil.which('apt-get') is None:
        return None, 'nft missing and no apt-get: packet loss skipped'
    done = run(['apt-get', 'install', '-y', '--no-install-recommends', 'nftables'], check=False)
    found = shutil.which('nft')
    if found:
        return found, 'installed nftables with apt-get'
    return None, f'apt-get install nftables failed ({done.returncode}): packet loss skipped'


class TwoHosts:
    """Two namespaces joined by a veth pair (module docstring); a context manager."""

    def __init__(self, tag: int) -> None:
        n = tag % 250 + 1
        self.ns = {'a': f'i2c-a-{tag}', 'b': f'i2c-b-{tag}'}
        self.dev = {'a': f'i2cva{tag % 100000}', 'b': f'i2cvb{tag % 100000}'}
        self.address = {'a': f'10.231.{n}.1', 'b': f'10.231.{n}.2'}
        self._made: list[str] = []

    def prefix(self, host: str) -> list[str]:
        """The command prefix that runs a program on ``host`` (``'a'`` or ``'b'``)."""
        return ['ip', 'netns', 'exec', self.ns[host]]

    def __enter__(self) -> TwoHosts:
        try:
            for host in ('a', 'b'):
                run(['ip', 'netns', 'add', self.ns[host]])
                self._made.append(self.ns[host])
            run(['ip', 'link', 'add', self.dev['a'], 'type', 'veth', 'peer', 'name',
                 self.dev['b']])
            for host in ('a', 'b'):
                ns, dev = self.ns[host], self.dev[host]
                run(['ip', 'link', 'set', dev, 'netns', ns])
                run(['ip', '-n', ns, 'addr', 'add', f'{self.address[host]}/24', 'dev', dev])
                run(['ip', '-n', ns, 'link', 'set', 'lo', 'up'])
                run(['ip', '-n', ns, 'link', 'set', dev, 'up'])
                run(['ip', '-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev])
        except (NetError, subprocess.TimeoutExpired):
            self.remove()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.remove()

    def remove(self) -> None:
        """Delete both namespaces (and so the veth pair); idempotent."""
        for ns in self._made:
            run(['ip', 'netns', 'del', ns], check=False)
        self._made = []
        run(['ip', 'link', 'del', self.dev['a']], check=False)

    def set_loss(self, nft: str, percent: int) -> None:
        """Drop ``percent`` % of the packets each way on ``a``'s veth end (0: none)."""
        ns, dev = self.ns['a'], self.dev['a']
        run([*self.prefix('a'), nft, 'delete', 'table', 'inet', LOSS_TABLE], check=False)
        if percent <= 0:
            return
        rules = (f'table inet {LOSS_TABLE} {{\n'
                 f'  chain input {{ type filter hook input priority 0; '
                 f'iifname "{dev}" numgen random mod 100 < {int(percent)} drop; }}\n'
                 f'  chain output {{ type filter hook output priority 0; '
                 f'oifname "{dev}" numgen random mod 100 < {int(percent)} drop; }}\n}}\n')
        done = subprocess.run(['ip', 'netns', 'exec', ns, nft, '-f', '-'], input=rules,
                              capture_output=True, text=True, timeout=30)
        if done.returncode != 0:
            raise NetError(f'nft in {ns}: {done.stderr.strip()}')

    def set_rate(self, rate: str | None) -> None:
        """Limit ``a``'s veth end to ``rate`` (``tbf``, e.g. ``'1mbit'``; ``None``: no limit)."""
        ns, dev = self.ns['a'], self.dev['a']
        run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'del', 'dev', dev, 'root'], check=False)
        if rate:
            run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'add', 'dev', dev, 'root', 'tbf',
                 'rate', rate, 'burst', '32kbit', 'latency', '400ms'])

    def netem_available(self) -> str | None:
        """``None`` if ``netem`` works on the link, else tc's reason (the delay is skipped)."""
        ns, dev = self.ns['a'], self.dev['a']
        done = run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'add', 'dev', dev, 'root',
                    'netem', 'delay', '10ms'], check=False)
        if done.returncode == 0:
            run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'del', 'dev', dev, 'root'],
                check=False)
            return None
        return (done.stderr.strip().splitlines() or ['tc failed'])[0]

    def set_delay(self, delay_ms: float) -> None:
        """Add ``delay_ms`` each way with ``netem`` (only where :meth:`netem_available`)."""
        for host in ('a', 'b'):
            run(['ip', 'netns', 'exec', self.ns[host], 'tc', 'qdisc', 'replace', 'dev',
                 self.dev[host], 'root', 'netem', 'delay', f'{delay_ms}ms'])


__all__ = ['NetError', 'TwoHosts', 'ensure_nft', 'missing_requirement', 'run']
