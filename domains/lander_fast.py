"""Lunar Lander rollouts without gymnasium's per-step overhead, bit for bit the same.

gymnasium's ``LunarLander`` (continuous, no wind, no rendering) is the
reference: :class:`FastLander` builds the same Box2D world with the same calls
in the same order, applies the same engine impulses computed by the same
double-precision expressions, and steps the world with the same arguments, so
Box2D (float32 inside) computes the same numbers.  What it leaves out is work
the features do not need:

- per step: ``np.clip``/``np.sign`` on the action (done once per control
  segment in plain floats, with the same rounding: float32 controls widened
  to float64), the shaping reward and the per-step observation: the loop
  keeps the body's raw values (position, velocity, angle, angular velocity,
  leg contacts) and the observation's arithmetic runs once per episode on
  all frames at once (the same double expressions elementwise, then rounded
  to float32 the way ``np.array(state, dtype=np.float32)`` rounds them);
- per rollout: the body and joint definitions (built once, the same Box2D
  calls as gymnasium's keyword arguments, including the joints' reference
  angle that pybox2d's definition sets from its bodies);
- per state: the random draws.  A state is the seed of
  ``env.reset(seed=...)``; the generator it seeds draws the terrain heights,
  the initial push and then two dispersion numbers per step, whatever the
  controls, so all of them are drawn once per state (in one array call,
  which yields the same doubles as gymnasium's scalar calls);
- the terrain: the world and its ground (moon) body are built once per
  state and kept (LRU of ``cache`` states); each rollout creates the lander
  and its legs and destroys them afterwards in reverse order, so Box2D's
  body and joint lists, its broad-phase proxy ids (a last-in-first-out free
  list) and hence its contact order are those of a fresh world.  A fresh
  world's first step has no warm-start ratio (``dtRatio = 0``) where a
  reused one has 1: it only scales the joints' and contacts' accumulated
  impulses, which are zero on the first step either way.

The equivalence is an empirical claim about pybox2d's Box2D as installed, so
``tests/test_lander_fast.py`` checks it on thousands of random control
sequences from many states, every observation bit for bit.  ``reuse_world=False``
builds a fresh world per rollout (the fallback should a Box2D build ever
behave otherwise).
"""

from __future__ import annotations

import math
import warnings
from collections import OrderedDict
from typing import Any

import numpy as np

__all__ = ["FastLander"]


def _box2d():
    # Box2D's SWIG bindings emit DeprecationWarnings while importing
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import Box2D
        from gymnasium.envs.box2d import lunar_lander as ll
        from gymnasium.utils import seeding
    return Box2D, ll, seeding


def _engine_settings(controls: np.ndarray) -> list[tuple[float, bool, float, float]]:
    """Per control segment, what gymnasium's ``step`` derives from the action every step, with its
    rounding (float32 controls widened to float64, clipped): (main power, side engine on, its
    direction, its power)."""
    settings = []
    for a0, a1 in np.clip(np.asarray(controls, dtype=np.float32), -1, +1).astype(np.float64).tolist():
        m_power = (min(max(a0, 0.0), 1.0) + 1.0) * 0.5 if a0 > 0.0 else 0.0
        side_on = abs(a1) > 0.5
        direction = (1.0 if a1 > 0 else -1.0) if side_on else 0.0
        s_power = min(max(abs(a1), 0.5), 1.0) if side_on else 0.0
        settings.append((m_power, side_on, direction, s_power))
    return settings


class _Contacts:
    """What gymnasium's contact detector records: a lander contact ends the game;
    each leg's ground contact (for the observation)."""

    def __init__(self, Box2D) -> None:
        outer = self

        class Listener(Box2D.b2ContactListener):
            def BeginContact(self, contact):
                a, b = contact.fixtureA.body, contact.fixtureB.body
                if outer.lander == a or outer.lander == b:
                    outer.game_over = True
                for i in range(2):
                    if outer.legs[i] in (a, b):
                        outer.ground[i] = True

            def EndContact(self, contact):
                a, b = contact.fixtureA.body, contact.fixtureB.body
                for i in range(2):
                    if outer.legs[i] in (a, b):
                        outer.ground[i] = False

        self.listener = Listener()
        self.lander = None
        self.legs: list = [None, None]
        self.game_over = False
        self.ground = [False, False]


class _State:
    """One reset seed: its terrain, initial push, dispersion numbers, and (when
    reused) its world with the ground body built."""

    def __init__(self, sim: FastLander, seed: int) -> None:
        ll = sim._ll
        rng, _ = sim._seeding.np_random(seed)
        W, H = ll.VIEWPORT_W / ll.SCALE, ll.VIEWPORT_H / ll.SCALE
        chunks = 11
        height = rng.uniform(0, H / 2, size=(chunks + 1,))
        chunk_x = [W / (chunks - 1) * i for i in range(chunks)]
        self.helipad_y = H / 4
        for k in range(chunks // 2 - 2, chunks // 2 + 3):
            height[k] = self.helipad_y
        smooth_y = [0.33 * (height[i - 1] + height[i + 0] + height[i + 1]) for i in range(chunks)]
        self.edges = [[(chunk_x[i], smooth_y[i]), (chunk_x[i + 1], smooth_y[i + 1])] for i in range(chunks - 1)]
        self.width = W
        self.force = (
            rng.uniform(-ll.INITIAL_RANDOM, ll.INITIAL_RANDOM),
            rng.uniform(-ll.INITIAL_RANDOM, ll.INITIAL_RANDOM),
        )
        # two per step: the reset's step, then max_frames more
        self.dispersion = (rng.uniform(-1.0, +1.0, size=2 * (sim.max_frames + 1)) / ll.SCALE).tolist()
        self.world: Any = None  # a Box2D world (untyped), once built

    def build_world(self, sim: FastLander):
        Box2D = sim._Box2D
        world = Box2D.b2World(gravity=(0, sim.gravity))
        world.contactListener = sim._contacts.listener
        moon = world.CreateStaticBody(shapes=Box2D.b2EdgeShape(vertices=[(0, 0), (self.width, 0)]))
        for p1, p2 in self.edges:
            moon.CreateEdgeFixture(vertices=[p1, p2], density=0, friction=0.1)
        return world


class FastLander:
    """Rollouts of gymnasium's continuous LunarLander, identical observations, less work.

    ``run(seed, controls)`` with controls (S, 2) float32-representable in [-1, 1]
    holds segment s for ``frames_per_segment`` frames, for at most ``max_frames``
    frames after the reset, and returns ``(obs, outcome)``: ``obs`` (L + 1, C)
    float32 including the reset's observation, C = 8 with ``full=True`` (all of
    gymnasium's observation) or 5 (position, velocity, angle), and ``outcome``
    as :meth:`LunarLanderDomain.rollout` names it."""

    def __init__(self, max_frames: int, frames_per_segment: int, *, cache: int = 16, reuse_world: bool = True) -> None:
        self.max_frames, self.frames_per_segment = int(max_frames), int(frames_per_segment)
        self.cache, self.reuse_world = int(cache), bool(reuse_world)
        self._Box2D, self._ll, self._seeding = _box2d()
        self.gravity = -10.0
        self._contacts = _Contacts(self._Box2D)
        self._states: OrderedDict = OrderedDict()
        self._defs: _Definitions | None = None

    def __getstate__(self) -> dict:  # Box2D worlds do not pickle: a copy rebuilds its own
        return {
            "max_frames": self.max_frames,
            "frames_per_segment": self.frames_per_segment,
            "cache": self.cache,
            "reuse_world": self.reuse_world,
        }

    def __setstate__(self, state: dict) -> None:
        FastLander.__init__(self, state.pop("max_frames"), state.pop("frames_per_segment"), **state)

    def _state(self, seed: int) -> _State:
        st = self._states.get(seed)
        if st is None:
            st = self._states[seed] = _State(self, seed)
            if len(self._states) > self.cache:
                self._states.popitem(last=False)
        else:
            self._states.move_to_end(seed)
        return st

    def _definitions(self) -> _Definitions:
        if self._defs is None:
            self._defs = _Definitions(self._Box2D, self._ll)
        return self._defs

    def run(self, seed: int, controls: np.ndarray, *, full: bool = False) -> tuple[np.ndarray, str]:
        st = self._state(int(seed))
        if self.reuse_world:
            if st.world is None:
                st.world = st.build_world(self)
            world = st.world
        else:
            world = st.build_world(self)
        c, defs = self._contacts, self._definitions()
        c.game_over, c.ground = False, [False, False]
        lander = world.CreateBody(defs.lander)
        c.lander = lander
        lander.ApplyForceToCenter(st.force, True)
        legs = defs.legs(world, lander)
        c.legs = legs
        try:
            values, outcome = self._fly(world, lander, st, np.asarray(controls))
        finally:
            c.lander, c.legs = None, [None, None]
            if self.reuse_world:
                for body in (legs[1], legs[0], lander):  # reverse order: the proxy ids come back as they were
                    world.DestroyBody(body)
        return self._observations(values, st.helipad_y, full), outcome

    def _fly(self, world, lander, st: _State, controls: np.ndarray) -> tuple[list, str]:
        """The episode after the reset: (the body's raw values, 8 per frame: x, y, vx, vy, angle,
        angular velocity, leg contacts; outcome), the controls held per segment.

        One loop per control segment with the engine settings bound; the engines' impulses
        written out in the loop (gymnasium's ``step``: the same double expressions in the same
        order), the observation's arithmetic left to :meth:`_observations`, vectorised."""
        ll, c, per, disp = self._ll, self._contacts, self.frames_per_segment, st.dispersion
        S = ll.SCALE
        step, impulse = world.Step, lander.ApplyLinearImpulse
        dt, vel_iter, pos_iter = 1.0 / ll.FPS, 6 * 30, 2 * 30
        half_w = ll.VIEWPORT_W / S / 2
        main_y = ll.MAIN_ENGINE_Y_LOCATION / S
        MAIN, SIDE, AWAY, HEIGHT = (
            ll.MAIN_ENGINE_POWER,
            ll.SIDE_ENGINE_POWER,
            ll.SIDE_ENGINE_AWAY,
            ll.SIDE_ENGINE_HEIGHT,
        )
        ground = c.ground
        sin, cos = math.sin, math.cos
        step(dt, vel_iter, pos_iter)  # the reset's step: no engine
        pos, vel = lander.position, lander.linearVelocity
        px, py, angle = pos.x, pos.y, lander.angle
        values = [px, py, vel.x, vel.y, angle, lander.angularVelocity, ground[0], ground[1]]
        push = values.extend
        for segment, (m_power, side_on, direction, s_power) in enumerate(_engine_settings(controls)):
            side_away = direction * AWAY / S
            for f in range(segment * per, min((segment + 1) * per, self.max_frames)):
                if m_power or side_on:
                    d0, d1 = disp[2 * f + 2], disp[2 * f + 3]
                    tip0, tip1 = sin(angle), cos(angle)
                    side0, side1 = -tip1, tip0
                    if m_power:
                        ox = tip0 * (main_y + 2 * d0) + side0 * d1
                        oy = -tip1 * (main_y + 2 * d0) - side1 * d1
                        impulse((-ox * MAIN * m_power, -oy * MAIN * m_power), (px + ox, py + oy), True)
                    if side_on:
                        ox = tip0 * d0 + side0 * (3 * d1 + side_away)
                        oy = -tip1 * d0 - side1 * (3 * d1 + side_away)
                        impulse(
                            (-ox * SIDE * s_power, -oy * SIDE * s_power),
                            (px + ox - tip0 * 17 / S, py + oy + tip1 * HEIGHT / S),
                            True,
                        )
                step(dt, vel_iter, pos_iter)
                pos, vel = lander.position, lander.linearVelocity
                px, py, angle = pos.x, pos.y, lander.angle
                push((px, py, vel.x, vel.y, angle, lander.angularVelocity, ground[0], ground[1]))
                if c.game_over or abs((px - half_w) / half_w) >= 1.0 or not lander.awake:
                    x = float(np.float32((px - half_w) / half_w))  # the outcome reads the float32 observation
                    return values, "crashed" if c.game_over else "left" if abs(x) >= 1.0 else "rested"
        return values, "timeout"

    def _observations(self, values: list, helipad_y: float, full: bool) -> np.ndarray:
        """gymnasium's observations (L + 1, 8), or (L + 1, 5) without ``full``, in float32 from the
        raw values: the same double expressions, elementwise (bit for bit the scalar ones)."""
        ll = self._ll
        S, FPS = ll.SCALE, ll.FPS
        half_w, half_h = ll.VIEWPORT_W / S / 2, ll.VIEWPORT_H / S / 2
        pad_y = helipad_y + ll.LEG_DOWN / S
        raw = np.array(values, dtype=np.float64).reshape(-1, 8)
        obs = np.empty((len(raw), 8 if full else 5), dtype=np.float32)
        obs[:, 0] = (raw[:, 0] - half_w) / half_w
        obs[:, 1] = (raw[:, 1] - pad_y) / half_h
        obs[:, 2] = raw[:, 2] * half_w / FPS
        obs[:, 3] = raw[:, 3] * half_h / FPS
        obs[:, 4] = raw[:, 4]
        if full:
            obs[:, 5] = 20.0 * raw[:, 5] / FPS
            obs[:, 6:8] = raw[:, 6:8]
        return obs


class _Definitions:
    """The lander's and its legs' body and joint definitions as gymnasium's reset makes them, built
    once: a body made from a kept definition is made by the same Box2D calls as from a new one."""

    def __init__(self, B, ll) -> None:
        S = ll.SCALE
        x0, y0 = ll.VIEWPORT_W / S / 2, ll.VIEWPORT_H / S
        self.lander = B.b2BodyDef(
            type=B.b2_dynamicBody,
            position=(x0, y0),
            angle=0.0,
            fixtures=B.b2FixtureDef(
                shape=B.b2PolygonShape(vertices=[(x / S, y / S) for x, y in ll.LANDER_POLY]),
                density=5.0,
                friction=0.1,
                categoryBits=0x0010,
                maskBits=0x001,
                restitution=0.0,
            ),
        )
        self.leg_bodies, self.joints = [], []
        for i in (-1, +1):
            self.leg_bodies.append(
                B.b2BodyDef(
                    type=B.b2_dynamicBody,
                    position=(x0 - i * ll.LEG_AWAY / S, y0),
                    angle=(i * 0.05),
                    fixtures=B.b2FixtureDef(
                        shape=B.b2PolygonShape(box=(ll.LEG_W / S, ll.LEG_H / S)),
                        density=1.0,
                        restitution=0.0,
                        categoryBits=0x0020,
                        maskBits=0x001,
                    ),
                )
            )
            rjd = B.b2RevoluteJointDef(
                localAnchorA=(0, 0),
                localAnchorB=(i * ll.LEG_AWAY / S, ll.LEG_DOWN / S),
                enableMotor=True,
                enableLimit=True,
                maxMotorTorque=ll.LEG_SPRING_TORQUE,
                motorSpeed=+0.3 * i,
            )
            if i == -1:
                rjd.lowerAngle, rjd.upperAngle = +0.9 - 0.5, +0.9
            else:
                rjd.lowerAngle, rjd.upperAngle = -0.9, -0.9 + 0.5
            self.joints.append(rjd)

    def legs(self, world, lander) -> list:
        """The two legs, each created and jointed to ``lander`` in gymnasium's order."""
        legs = []
        for body_def, rjd in zip(self.leg_bodies, self.joints):
            leg = world.CreateBody(body_def)
            rjd.bodyA, rjd.bodyB = lander, leg
            rjd.referenceAngle = leg.angle - lander.angle  # what the definition's constructor sets from its bodies
            world.CreateJoint(rjd)
            legs.append(leg)
        rjd.bodyA = rjd.bodyB = None
        return legs
