"""plot_run's disturbance figure: the wind the simulator applied and the true external wrench
(``true_disturbance``) against the controller's estimate (``disturbance_estimate``, when the bag
has it), all in map ENU."""
from __future__ import annotations

import numpy as np

from core_pkg.ros_io.odometry import stamp_ns

TOPICS = ('wind', 'true_disturbance', 'disturbance_estimate')


def _series(msgs: list, t0: float, get) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([stamp_ns(m.header.stamp) * 1e-9 for m in msgs]) - t0
    return t, np.array([get(m) for m in msgs]).reshape(-1, 3)


def _xyz(v) -> list[float]:
    return [v.x, v.y, v.z]


def draw(plt, run: dict, t0: float, save, skip, topic) -> None:
    """The figure 'disturbance' (wind; force and torque, true vs estimated), or a skip note."""
    wind, truth, estimate = (run.get(name, []) for name in TOPICS)
    if not wind and not truth:
        skip('disturbance', f"{topic('wind')} or {topic('true_disturbance')}")
        return
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    colours = ('tab:blue', 'tab:orange', 'tab:green')
    if wind:
        t, w = _series(wind, t0, lambda m: _xyz(m.vector))
        for i, name in enumerate('xyz'):
            axes[0].plot(t, w[:, i], color=colours[i], label=f'wind {name}')
    for row, part, unit in ((1, 'force', 'N'), (2, 'torque', 'N m')):
        for msgs, style, label in ((truth, '-', 'true'), (estimate, '--', 'estimate')):
            if not msgs:
                continue
            t, f = _series(msgs, t0, lambda m: _xyz(getattr(m.wrench, part)))
            for i, name in enumerate('xyz'):
                axes[row].plot(t, f[:, i], style, color=colours[i], lw=1,
                               label=f'{label} {name}')
        axes[row].set_ylabel(f'{part} [{unit}]')
        axes[row].legend(fontsize=7, ncol=6)
    axes[0].set_ylabel('wind [m/s]')
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title('wind and external wrench on Eq. (5) (map, ENU)'
                      + ('' if estimate else f"; no {topic('disturbance_estimate')} in the bag"))
    axes[2].set_xlabel('t [s]')
    save(fig, 'disturbance')
