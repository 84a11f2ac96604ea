"""The text of ``i2c-ros bench`` from its result (:func:`i2c_ros.evaluation.benchmarks.run`)."""
from __future__ import annotations

from i2c_ros.evaluation.benchmarks import ARM_FIGURES, AUTHORS_MS_PER_ITER, ROBOT_FIGURES


def format_report(r: dict) -> str:
    """The readable table of :func:`run`'s result."""
    m = r['machine']
    s = r['settings']
    lines = [f"i2c speed ({m['cpu']}, {m['cores']} cores, load {m['load_average']}; "
             f"python {m['python']}, numpy {m['numpy']}, numba {m['numba']})",
             f"i2c_ros {m['i2c_ros']}, commit {m['commit'] or 'unknown'}, {m['date_utc']}",
             f"medians over {s['runs']} runs of {s['iterations']} EM iterations, mode expert",
             '',
             f"{'task':10s} {'inference':10s} {'ms/iter':>9s} {'authors':>9s} {'speed-up':>9s}"]
    for name in ('pendulum', 'cartpole'):
        for inference in ('cubature', 'linearize'):
            ms = r[f'{name}_{inference}_ms_per_iter']
            if inference == 'cubature':
                ref = AUTHORS_MS_PER_ITER[name]
                lines.append(f'{name:10s} {inference:10s} {ms:9.3f} {ref:9.1f} '
                             f'{ref / ms:8.0f}x')
            else:
                lines.append(f"{name:10s} {inference:10s} {ms:9.3f} {'':>9s} {'':>9s}")
    user = r.get('user_task', {})
    if 'skipped' in user:
        lines.append(f"user task: skipped ({user['skipped']})")
    elif user:
        lines.append(f"pendulum as a user module, cubature: compiled "
                     f"{r['user_task_compiled_ms_per_iter']:.3f} ms/iter, numpy "
                     f"{r['user_task_numpy_ms_per_iter']:.3f} ms/iter (built-in "
                     f"{r['pendulum_cubature_ms_per_iter']:.3f})")
    lines += ['', f"{'replanning':10s} {'horizon':>8s} {'iters':>6s} {'shift':>6s} "
              f"{'median ms':>10s} {'max ms':>8s} {'period ms':>10s} {'act us':>8s}"]
    for name, p in r['replanning'].items():
        lines.append(f"{name:10s} {p['horizon']:8d} {p['iterations_per_replan']:6d} "
                     f"{p['shift_steps']:6.0f} {p['replan_ms']:10.2f} {p['replan_ms_max']:8.2f} "
                     f"{p['period_ms']:10.1f} {p['act_us']:8.1f}")
        if p['failed_replans']:
            lines.append(f"  ({p['failed_replans']} replans failed and restarted cold)")
    rb = r.get('robots', {})
    if 'skipped' in rb:
        lines.append(f"robots: skipped ({rb['skipped']})")
    elif rb:
        lines += ['', f"{'robot':16s} {'inference':10s} {'H':>4s} {'ms/iter':>9s} "
                  f"{'best schedule':>14s}"]
        for name, inference, H in ROBOT_FIGURES:
            lines.append(f"{name:16s} {inference:10s} {H:4d} "
                         f"{rb[f'{name}_{inference}_ms_per_iter']:9.3f} "
                         f"{rb[f'{name}_{inference}_best_ms_per_iter']:14.3f}")
        lines += [f"{'ur5_reach limits':16s} {inference:10s} {100:4d} "
                  f"{rb.get(f'ur5_reach_limits_{inference}_ms_per_iter', float('nan')):9.3f}"
                  for inference in ('linearize', 'cubature')]
        lines += [f"{arm + '_reach':16s} {inference:10s} {H:4d} "
                  f"{rb.get(f'{arm}_reach_{inference}_ms_per_iter', float('nan')):9.3f}"
                  for arm, inference, H in ARM_FIGURES if 'arms_skipped' not in rb]
        for name in ('double_pendulum', 'ur5_reach'):
            p = rb[f'{name}_replanning']
            lines.append(f"{name} replanning: {p['replan_ms']:.2f} ms median, "
                         f"{p['replan_ms_max']:.2f} max, period {p['period_ms']:.1f} ms")
    hc = r['horizon_curve']
    lines += ['', f"ms per iteration against the horizon ({hc['task']}, {hc['inference']})",
              f"{'H':>6s} {'ms/iter':>9s} {'us/step':>8s}"]
    for p in hc['points']:
        lines.append(f"{p['horizon']:6d} {p['ms_per_iter']:9.3f} {p['us_per_step']:8.2f}")
    fit = hc['fit']
    lines.append(f"linear fit: {fit['slope'] * 1e3:.3f} us/step + {fit['intercept']:.3f} ms, "
                 f"R^2 = {fit['r2']:.5f}, max deviation {100 * fit['max_rel_deviation']:.1f} %")
    dc = r['dimension_curve']
    lines += ['', f"ms per iteration against the state dimension ({dc['task']}, "
              f"H = {dc['horizon']}, {dc['inference']})",
              f"{'nx':>4s} {'nu':>4s} {'ms/iter':>9s}"]
    for p in dc['points']:
        lines.append(f"{p['nx']:4d} {p['nu']:4d} {p['ms_per_iter']:9.3f}")
    return '\n'.join(lines)


__all__ = ['format_report']
