"""Pictures of trajectories for people: SVG drawn here (no plotting library) and the
lander's animation from gymnasium's own rendered frames.

- :func:`curves_svg`: the linear system's states and piecewise-constant controls over time;
- :func:`pizza_svg`: the pizza from above, the existing toppings and the candidate;
- :func:`bars_svg`: weights (or features) as signed horizontal bars;
- :func:`lander_animation`: an animated WebP of the episode (``render_mode="rgb_array"``);
- :func:`frames_animation`: an animated WebP of any list of rendered frames (the lander's path generalised);
- :func:`crop_box`: the part of a domain's frames that ever differs from the background;
- :func:`series_svg`: every observation dimension of a rollout over time (environments without frames).
"""

from __future__ import annotations

import io
import json
from html import escape
from typing import Any

import numpy as np

__all__ = [
    "curves_svg",
    "pizza_svg",
    "bars_svg",
    "lander_animation",
    "frames_animation",
    "crop_box",
    "series_svg",
    "COLORS",
]

COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


def _polyline(xs, ys, color: str, width: float = 1.6, dash: str = "") -> str:
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in zip(xs, ys))
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    return f'<polyline fill="none" stroke="{color}" stroke-width="{width}"{extra} points="{pts}"/>'


def curves_svg(
    states: np.ndarray,
    controls: np.ndarray,
    hold: int,
    *,
    scale: tuple[float, float] | None = None,
    width: int = 380,
    height: int = 250,
) -> str:
    """States (T + 1, n) on top, controls (S, m) held ``hold`` steps below; goal 0 dashed.
    ``scale``: the state axis range, shared by pictures that are compared."""
    states, controls = np.asarray(states, dtype=float), np.asarray(controls, dtype=float)
    lo, hi = scale if scale is not None else (min(0.0, float(states.min())), max(0.0, float(states.max())))
    if hi - lo < 1e-9:
        hi = lo + 1.0
    axes = _CurvesAxes(width, height, len(states) - 1, lo, hi)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="curves" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" role="img" aria-label="states and controls over time">',
        *axes.frame(),
        *axes.legend(states.shape[1]),
        *axes.state_lines(states),
        *axes.control_steps(controls, hold),
        f'<text x="{axes.right}" y="{height - 2}" font-size="9" text-anchor="end">time &#8594;</text>',
        "</svg>",
    ]
    return "".join(parts)


class _CurvesAxes:
    """The two charts of :func:`curves_svg` (states on top, controls below, over the same time
    axis) and what is drawn on them."""

    def __init__(self, width: int, height: int, t_max: int, lo: float, hi: float) -> None:
        self.t_max, self.lo, self.hi = t_max, lo, hi
        self.left, self.right, self.top_h, self.bot_h = 34, width - 8, height * 0.55, height * 0.30
        self.top0, self.bot0 = 8.0, 8.0 + self.top_h + 22

    def x_of(self, t: Any) -> np.ndarray:
        return self.left + (self.right - self.left) * np.asarray(t, dtype=float) / max(self.t_max, 1)

    def y_state(self, v: Any) -> np.ndarray:
        return self.top0 + self.top_h * (self.hi - np.asarray(v, dtype=float)) / (self.hi - self.lo)

    def y_control(self, v: Any) -> np.ndarray:
        return self.bot0 + self.bot_h * (1.0 - np.asarray(v, dtype=float)) / 2.0

    def frame(self) -> list[str]:
        """Both charts' backgrounds, the dashed goal line and the axes' end values."""
        left, right, top0, bot0 = self.left, self.right, self.top0, self.bot0
        parts = [
            f'<rect x="{left}" y="{top0}" width="{right - left}" height="{self.top_h:.1f}" '
            'fill="#fafafa" stroke="#ccc"/>',
            f'<rect x="{left}" y="{bot0:.1f}" width="{right - left}" height="{self.bot_h:.1f}" '
            'fill="#fafafa" stroke="#ccc"/>',
            _polyline([left, right], [float(self.y_state(0.0))] * 2, "#000", 0.8, "4 3"),
        ]
        for v in (self.lo, self.hi):
            y = float(self.y_state(v)) + 4
            parts.append(f'<text x="{left - 3}" y="{y:.1f}" font-size="9" text-anchor="end">{v:.1f}</text>')
        for u in (-1, 1):
            y = float(self.y_control(u)) + 4
            parts.append(f'<text x="{left - 3}" y="{y:.1f}" font-size="9" text-anchor="end">{u}</text>')
        return parts

    def legend(self, n: int) -> list[str]:
        """The charts' titles and the colours of x_i and p_i (they share one)."""
        parts = [
            f'<text x="{self.left + 3}" y="{self.top0 + 11}" font-size="10" fill="#555">x1 to x4 (goal: 0)</text>',
            f'<text x="{self.left + 3}" y="{self.bot0 - 5:.1f}" font-size="10" fill="#555">pushes p1 to p4</text>',
        ]
        for i in range(n):
            parts.append(
                f'<text x="{self.right - 4 - 32 * (n - 1 - i)}" y="{self.top0 + 11}" font-size="10" '
                f'text-anchor="end" fill="{COLORS[i % len(COLORS)]}">x{i + 1}/p{i + 1}</text>'
            )
        return parts

    def state_lines(self, states: np.ndarray) -> list[str]:
        """One line per state dimension over time, clipped to the chart's range."""
        ts = np.arange(self.t_max + 1)
        return [
            _polyline(self.x_of(ts), self.y_state(np.clip(states[:, i], self.lo, self.hi)), COLORS[i % len(COLORS)])
            for i in range(states.shape[1])
        ]

    def control_steps(self, controls: np.ndarray, hold: int) -> list[str]:
        """One step line per control: each part's value held ``hold`` time steps."""
        parts = []
        for i in range(controls.shape[1]):
            xs, ys = [], []
            for s, u in enumerate(controls[:, i]):
                xs += [s * hold, (s + 1) * hold]
                ys += [u, u]
            parts.append(_polyline(self.x_of(xs), self.y_control(ys), COLORS[i % len(COLORS)], 1.3))
        return parts


def pizza_svg(
    toppings: np.ndarray,
    point,
    radius: float,
    topping_radius: float,
    spacing: float,
    *,
    size: int = 260,
    element_id: str | None = None,
) -> str:
    """The pizza from above (x right, y up, cm); ``point`` the candidate topping (or None).
    With ``element_id`` the picture is interactive (the page moves the candidate)."""
    r = radius * 1.06
    ident = f' id="{escape(element_id)}"' if element_id else ""
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="pizza"{ident} width="{size}" height="{size}" '
        f'viewBox="{-r:.2f} {-r:.2f} {2 * r:.2f} {2 * r:.2f}" data-radius="{radius}" '
        f'data-reach="{radius - topping_radius}" data-toppings="{json.dumps(np.asarray(toppings).round(4).tolist())}" role="img" aria-label="pizza from above">',
        '<g transform="scale(1,-1)">',
        f'<circle cx="0" cy="0" r="{radius}" fill="#e8c07d" stroke="#b8863b" stroke-width="0.4"/>',
        f'<line x1="0" y1="{-radius}" x2="0" y2="{radius}" stroke="#000" stroke-width="0.08" opacity="0.4"/>',
    ]
    for c in np.asarray(toppings, dtype=float):
        parts.append(f'<circle cx="{c[0]:.3f}" cy="{c[1]:.3f}" r="{topping_radius}" fill="#a33"/>')
    show = point is not None
    p = np.asarray(point if show else [0.0, 0.0], dtype=float)
    nearest = np.asarray(toppings)[int(np.argmin(np.linalg.norm(np.asarray(toppings) - p, axis=1)))]
    vis = "" if show else ' visibility="hidden"'
    parts.append(
        f'<circle class="ring" cx="{nearest[0]:.3f}" cy="{nearest[1]:.3f}" r="{spacing}" fill="none" '
        f'stroke="#000" stroke-width="0.12" stroke-dasharray="0.5 0.4"{vis}/>'
    )
    parts.append(
        f'<circle class="candidate" cx="{p[0]:.3f}" cy="{p[1]:.3f}" r="{topping_radius}" fill="#2a7" '
        f'stroke="#000" stroke-width="0.3"{vis}/>'
    )
    parts.append("</g></svg>")
    return "".join(parts)


def bars_svg(values, names, *, width: int = 300) -> str:
    """Signed horizontal bars in [-1, 1], one per feature, labelled."""
    values = np.clip(np.asarray(values, dtype=float), -1, 1)
    row, label_w = 18, 130
    height = row * len(values) + 6
    mid = label_w + (width - label_w) / 2
    half = (width - label_w) / 2 - 4
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="bars" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" role="img" aria-label="learned weights">',
        f'<line x1="{mid}" y1="0" x2="{mid}" y2="{height}" stroke="#888" stroke-width="1"/>',
    ]
    for i, (v, name) in enumerate(zip(values, names)):
        y = 3 + i * row
        x0, w = (mid, v * half) if v >= 0 else (mid + v * half, -v * half)
        color = "#2a7" if v >= 0 else "#c44"
        parts.append(
            f'<text x="{label_w - 6}" y="{y + 12}" font-size="11" text-anchor="end">{escape(str(name))}</text>'
        )
        parts.append(
            f'<rect class="bar" data-value="{v:.4f}" x="{x0:.1f}" y="{y + 2}" width="{max(w, 0.5):.1f}" '
            f'height="{row - 5}" fill="{color}"/>'
        )
    parts.append("</svg>")
    return "".join(parts)


class _EveryNth:
    """An environment that renders only every ``every``-th frame and the last one (the
    others render as None): the domain's own rollout, a third of the drawing."""

    def __init__(self, env, every: int) -> None:
        self.env, self.every, self.count, self.last = env, int(every), 0, False

    def reset(self, **kwargs):
        self.count, self.last = 0, False
        return self.env.reset(**kwargs)

    def step(self, action):
        out = self.env.step(action)
        self.last = bool(out[2] or out[3])
        return out

    def render(self):
        i, self.count = self.count, self.count + 1
        return self.env.render() if i % self.every == 0 or self.last else None

    def __getattr__(self, name):
        return getattr(self.env, name)


def lander_animation(
    domain, env, state, controls, *, every: int = 3, size: tuple[int, int] = (300, 200)
) -> tuple[bytes, str]:
    """(animated WebP bytes, outcome) of one lander episode from gymnasium's rendered frames
    (``env`` renders ``rgb_array``; every ``every``-th frame, shown in real time), the final
    frame held for a second."""
    from PIL import Image

    frames: list = []
    _, obs, outcome = domain.rollout(state, np.asarray(controls, dtype=float), env=_EveryNth(env, every), frames=frames)
    picked = [f for f in frames if f is not None]
    images = [Image.fromarray(np.asarray(f)).resize(size) for f in picked]
    fps = int(getattr(env, "metadata", {}).get("render_fps", 50) or 50)
    durations = [int(1000 * every / fps)] * (len(images) - 1) + [1000]
    out = io.BytesIO()
    images[0].save(
        out, format="WEBP", save_all=True, append_images=images[1:], duration=durations, loop=0, quality=70, method=0
    )
    return out.getvalue(), outcome


def frames_animation(
    frames, *, fps: float, every: int = 1, size: tuple[int, int] | None = None, hold_ms: int = 1000
) -> bytes:
    """Animated WebP bytes of ``frames`` (H x W x 3 arrays, one per ``every`` environment steps,
    shown in real time at the environment's ``fps``), the last frame held ``hold_ms``; ``size``
    (width, height) resizes, keeping the aspect ratio when one of them is 0."""
    from PIL import Image

    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if not images:
        raise ValueError("frames_animation needs at least one frame")
    if size is not None:
        w, h = size
        w0, h0 = images[0].size
        w, h = (w or round(w0 * h / h0)), (h or round(h0 * w / w0))
        images = [im.resize((int(w), int(h))) for im in images]
    step_ms = max(20, int(round(1000 * every / max(float(fps), 1e-6))))
    durations = [step_ms] * (len(images) - 1) + [int(hold_ms)]
    out = io.BytesIO()
    images[0].save(
        out, format="WEBP", save_all=True, append_images=images[1:], duration=durations, loop=0, quality=70, method=0
    )
    return out.getvalue()


def crop_box(frames, *, pad: int = 8, min_side: int = 48) -> tuple[int, int, int, int] | None:
    """(r0, r1, c0, c1): the bounding box (padded by ``pad``, at least ``min_side`` pixels a side) of
    every pixel that differs from the top-left pixel's colour in any of ``frames``, or None when
    none does.  A pendulum drawn small in the middle of a white 500 x 500 canvas fills its box."""
    arr = [np.asarray(f) for f in frames]
    if not arr:
        return None
    h, w = arr[0].shape[:2]
    mask = np.zeros((h, w), dtype=bool)
    for f in arr:
        mask |= np.any(f != f[:1, :1], axis=-1)
    if not mask.any():
        return None
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    (r0, r1), (c0, c1) = _span(rows[0], rows[-1], h, pad, min_side), _span(cols[0], cols[-1], w, pad, min_side)
    return r0, r1, c0, c1


def _span(lo: int, hi: int, size: int, pad: int, min_side: int) -> tuple[int, int]:
    lo, hi = max(0, int(lo) - pad), min(size, int(hi) + 1 + pad)
    grow = max(0, min(min_side, size) - (hi - lo))
    lo = max(0, lo - grow // 2)
    return lo, min(size, max(hi, lo + min(min_side, size)))


def series_svg(observations, *, names=None, width: int = 380, height: int = 200) -> str:
    """Every column of ``observations`` (L + 1, n) over the steps, each scaled to its own range
    (the range in the legend), for environments that render no frames."""
    obs = np.asarray(observations, dtype=float).reshape(len(observations), -1)
    n = obs.shape[1]
    names = list(names) if names is not None else [f"obs {i + 1}" for i in range(n)]
    left, right, top, bottom = 8, width - 8, 8, height - 34
    t_max = max(len(obs) - 1, 1)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="series" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" role="img" aria-label="observations over time">',
        f'<rect x="{left}" y="{top}" width="{right - left}" height="{bottom - top}" fill="#fafafa" stroke="#ccc"/>',
    ]
    for i in range(n):
        lo, hi = float(obs[:, i].min()), float(obs[:, i].max())
        span = hi - lo if hi - lo > 1e-12 else 1.0
        xs = left + (right - left) * np.arange(len(obs)) / t_max
        ys = bottom - (bottom - top) * (obs[:, i] - lo) / span
        color = COLORS[i % len(COLORS)]
        parts.append(_polyline(xs, ys, color))
        parts.append(
            f'<text x="{left + 4 + (i % 3) * ((right - left) // 3)}" y="{bottom + 13 + 11 * (i // 3)}" '
            f'font-size="9" fill="{color}">{escape(str(names[i]))} [{lo:.2g}, {hi:.2g}]</text>'
        )
    parts.append(f'<text x="{right}" y="{top + 10}" font-size="9" text-anchor="end">step {len(obs) - 1}</text>')
    parts.append("</svg>")
    return "".join(parts)
