"""Matplotlib pictures of a :class:`~inquire_opt.domains.gymnasium.GymnasiumDomain` trajectory:
a filmstrip of its rendered frames (or its observations over time) beside its features as bars."""

from __future__ import annotations

import numpy as np

__all__ = ["render_figure"]


def render_figure(domain, trajectory, *, w=None, ax=None, n_frames: int = 5):
    """The figure: left, ``n_frames`` frames spread over the episode (``render_mode="rgb_array"``)
    or, without frames, every observation dimension over time; right, the features as bars.
    With ``ax`` given only the left picture is drawn there."""
    import matplotlib.pyplot as plt

    phi, obs, act = domain.rollout(trajectory.state, trajectory.controls)
    frames = domain.frames(trajectory)
    if ax is None:
        fig, (ax, bars) = plt.subplots(1, 2, figsize=(9.0, 2.6), gridspec_kw={"width_ratios": [3, 1.2]})
    else:
        fig, bars = ax.figure, None
    if frames:
        pick = np.unique(np.linspace(0, len(frames) - 1, max(1, int(n_frames))).round().astype(int))
        ax.imshow(np.concatenate([frames[i] for i in pick], axis=1))
        ax.set_xticks([(k + 0.5) * frames[0].shape[1] for k in range(len(pick))])
        ax.set_xticklabels([f"frame {i}" for i in pick], fontsize=7)
        ax.set_yticks([])
    else:
        flat = np.asarray(obs, dtype=float).reshape(len(obs), -1)
        for i in range(flat.shape[1]):
            ax.plot(np.arange(len(flat)), flat[:, i], lw=1.2, label=f"obs {i + 1}")
        ax.set_xlabel("step")
        ax.legend(fontsize=6, ncol=min(4, flat.shape[1]))
    ended = "ended" if len(act) < domain.horizon else "ran"
    title = f"{domain.env_id}, seed {trajectory.state}: {ended} {len(act)} of {domain.horizon} steps"
    if w is not None:
        title += f", reward phi.w = {float(phi @ domain.check_weights(w)):.4f}"
    ax.set_title(title, fontsize=9)
    if bars is not None:
        y = np.arange(domain.dim)
        bars.barh(y, phi, color=["#2a7" if v >= 0 else "#c44" for v in phi])
        bars.set_yticks(y)
        bars.set_yticklabels(domain.feature_names, fontsize=7)
        bars.invert_yaxis()
        bars.set_title("features", fontsize=9)
        fig.tight_layout()
    return fig
