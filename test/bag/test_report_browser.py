"""The HTML report in a real browser: headless Chromium screenshots show the figures."""
from __future__ import annotations

import base64
import os
import re
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
INSTALLER = ROOT / 'scripts' / 'install-chromium.sh'
NAMES = ('chromium', 'chromium-browser', 'google-chrome-stable', 'google-chrome')


def _find() -> str | None:
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope='module')
def chromium() -> str:
    path = _find()
    if path is None:
        try:
            subprocess.run([str(INSTALLER)], capture_output=True, timeout=900, check=False)
        except (OSError, subprocess.TimeoutExpired):
            pass
        path = _find()
    if path is None:
        pytest.skip('Chromium is not installed and scripts/install-chromium.sh could not '
                    'install it')
    return path


def screenshot(browser: str, page: Path, out: Path, profile: Path) -> np.ndarray:
    """Render ``page`` headless and return the screenshot as an RGB float array."""
    import matplotlib.image

    cmd = [browser, '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
           '--no-first-run', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', f'--user-data-dir={profile}', f'--screenshot={out}',
           '--window-size=1200,2000', page.as_uri()]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert out.is_file(), err.decode(errors='replace')[-2000:]
    image = matplotlib.image.imread(out)
    return image[..., :3].astype(float)


def colored(image: np.ndarray) -> int:
    """Pixels with a clear hue (the figures' lines and bands; text is grey)."""
    return int(((image.max(axis=-1) - image.min(axis=-1)) > 0.25).sum())


def test_report_shows_its_figures(chromium: str, mcap_bag: Path, tmp_path: Path) -> None:
    from i2c_ros.analysis.analyze import analyze_bag
    from i2c_ros.analysis.plots import render
    from i2c_ros.analysis.report import render_html, write_report

    analysis = analyze_bag(mcap_bag)
    pngs = render(analysis)
    page = write_report(analysis, tmp_path / 'report.html', pngs)
    images = re.findall(r'<img[^>]*src="data:image/png;base64,([^"]*)"', page.read_text())
    assert len(images) == len(pngs) and all(len(b) > 1000 for b in images)
    assert all(base64.b64decode(b)[:4] == b'\x89PNG' for b in images)
    plain = tmp_path / 'plain.html'
    plain.write_text(render_html(analysis, {}))
    with_figures = screenshot(chromium, page, tmp_path / 'report.png', tmp_path / 'p1')
    without = screenshot(chromium, plain, tmp_path / 'plain.png', tmp_path / 'p2')
    assert with_figures.shape[0] >= 1000 and with_figures.shape[1] >= 1000
    ink, text_ink = ((img.min(axis=-1) < 0.95).mean() for img in (with_figures, without))
    assert text_ink > 0.01, f'the page looks blank ({text_ink:.3f} non-white)'
    assert ink > text_ink + 0.01, 'the figures add nothing to the page'
    assert colored(without) < 200
    assert colored(with_figures) > 2000, 'no figure was decoded and drawn'
