"""LunarLander with per-instance main-engine power, side-engine power and lander mass.

Built on Gymnasium's own ``LunarLander`` (v3) and Box2D. Gymnasium reads the engine
powers from module constants and the hull density from a literal, so changing them
leaks into every instance; here each instance holds its own values and applies them
in its own step. The paper's numbers map onto Gymnasium's physics as multipliers
of Gymnasium's defaults:

============  =======  ================================  =======================
paper name    nominal  Gymnasium quantity                 value used
============  =======  ================================  =======================
``main``      20.0     ``MAIN_ENGINE_POWER`` = 13.0       ``13.0 * main / 20``
``side``      1.0      ``SIDE_ENGINE_POWER`` = 0.6        ``0.6 * side / 1``
``mass``      8.0      hull density 5.0 (mass ~4.82)      density ``5.0 * mass / 8``
============  =======  ================================  =======================

At the nominal values every step equals Gymnasium's ``LunarLander-v3`` (tested).
The batched form is in :mod:`envs.lunar_lander.vector`.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import Box2D
import gymnasium
import numpy as np
from gymnasium.envs.box2d import lunar_lander as gll

from envs import actions as check_actions
from envs.parameters import ParameterSpec, resolve_params, single_reset_params

PARAMETERS: dict[str, ParameterSpec] = {
    "main": ParameterSpec(20.0, (0.0, 100.0), "main engine power, paper units (20 = Gymnasium's 13.0)"),
    "side": ParameterSpec(1.0, (0.0, 5.0), "side engine power, paper units (1 = Gymnasium's 0.6)"),
    "mass": ParameterSpec(8.0, (0.5, 40.0), "lander hull mass, paper units (8 = Gymnasium's density 5.0)"),
}
MAIN_SCALE = gll.MAIN_ENGINE_POWER / PARAMETERS["main"].nominal
SIDE_SCALE = gll.SIDE_ENGINE_POWER / PARAMETERS["side"].nominal
DENSITY_SCALE = 5.0 / PARAMETERS["mass"].nominal
MAX_STEPS = 1000
WORLD_W, WORLD_H = gll.VIEWPORT_W / gll.SCALE, gll.VIEWPORT_H / gll.SCALE


class _Definitions:
    """The Box2D definitions of Gymnasium's ``LunarLander.reset`` with its values, built once (``_definitions``)."""

    def __init__(self):
        b2, scale = Box2D.b2, gll.SCALE
        self.ground = b2.bodyDef(type=Box2D.b2_staticBody)  # the moon, at the origin
        self.floor = b2.fixtureDef(shape=b2.edgeShape(vertices=[(0, 0), (WORLD_W, 0)]))  # pybox2d's defaults
        self.edge_shape = b2.edgeShape(vertices=[(0, 0), (1, 0)])  # its vertices are set per chunk
        self.edge = b2.fixtureDef(shape=self.edge_shape, density=0, friction=0.1)
        x0, y0 = WORLD_W / 2, WORLD_H
        self.hull_body = b2.bodyDef(type=Box2D.b2_dynamicBody, position=(x0, y0), angle=0.0)
        self.hull = b2.fixtureDef(
            shape=b2.polygonShape(vertices=[(x / scale, y / scale) for x, y in gll.LANDER_POLY]),
            density=5.0,
            friction=0.1,
            categoryBits=0x0010,
            maskBits=0x001,
            restitution=0.0,
        )
        self.leg = b2.fixtureDef(
            shape=b2.polygonShape(box=(gll.LEG_W / scale, gll.LEG_H / scale)),
            density=1.0,
            restitution=0.0,
            categoryBits=0x0020,
            maskBits=0x001,
        )
        self.leg_bodies, self.joints = [], []
        for i in (-1, +1):
            self.leg_bodies.append(
                b2.bodyDef(type=Box2D.b2_dynamicBody, position=(x0 - i * gll.LEG_AWAY / scale, y0), angle=i * 0.05)
            )
            joint = b2.revoluteJointDef(
                localAnchorA=(0, 0),
                localAnchorB=(i * gll.LEG_AWAY / scale, gll.LEG_DOWN / scale),
                enableMotor=True,
                enableLimit=True,
                maxMotorTorque=gll.LEG_SPRING_TORQUE,
                motorSpeed=+0.3 * i,
            )
            joint.lowerAngle, joint.upperAngle = (+0.9 - 0.5, +0.9) if i == -1 else (-0.9, -0.9 + 0.5)
            self.joints.append(joint)


@functools.cache
def _definitions() -> _Definitions:
    """The process's one set of definitions (made at the first reset)."""
    return _Definitions()


class LunarLanderEnv(gll.LunarLander):
    """Gymnasium's LunarLander with ``reset(options={"params": {"main", "side", "mass"}})``.

    Discrete (4 actions: noop, left engine, main engine, right engine) by default;
    ``continuous=True`` gives Gymnasium's 2-D Box. ``info["params"]`` reports the
    episode's parameters. Wind is not supported (``enable_wind=True`` is refused).

    Example:
        >>> import gymnasium, envs
        >>> env = gymnasium.make("cskill/LunarLander-v0")
        >>> obs, info = env.reset(seed=0, options={"params": {"mass": 12.0}})
        >>> info["params"]["mass"]
        12.0
    """

    parameter_specs = PARAMETERS

    def __init__(self, render_mode: str | None = None, continuous: bool = False, **kwargs: Any):
        if kwargs.get("enable_wind"):
            raise ValueError(
                "cskill/LunarLander does not model wind (the paper varies main, side and mass); "
                "use Gymnasium's LunarLander-v3 for wind"
            )
        super().__init__(render_mode=render_mode, continuous=continuous, **kwargs)
        self.params = {k: p.nominal for k, p in PARAMETERS.items()}
        self._mass_pending = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        params = resolve_params(PARAMETERS, single_reset_params(options), 1)
        return self._start(seed, {k: float(v[0]) for k, v in params.items()})

    def _start(self, seed: int | None, params: dict[str, float]):
        """``reset`` with checked parameters (the batched env checks them for all landers at once)."""
        self.params = params
        self._mass_pending = True  # applied before the first world step, inside Gymnasium's reset
        obs, _ = self._gymnasium_reset(seed)
        return obs, {"params": dict(params)}

    def _gymnasium_reset(self, seed: int | None):
        """Gymnasium's ``LunarLander.reset``, statement for statement, with its Box2D definitions built once.

        Gymnasium builds every body and fixture through pybox2d's keyword layer (a new definition object and a
        ``setattr`` per keyword, per episode); that layer was most of a reset's cost. Here the definitions that
        never change are built once per process and the per-episode ones are filled in place. The world gets the
        same bodies, fixtures and joints with the same values in the same order, and the generator is drawn
        from in the same order, so every episode is Gymnasium's (tested against ``LunarLander-v3``, episode
        for episode, and world for world).
        """
        if self.render_mode is not None:  # rendering reads Gymnasium's decorations: its own reset
            return super().reset(seed=seed)
        self._reseed(seed)
        self._destroy()
        d = _definitions()
        self.world = world = Box2D.b2World(gravity=(0, self.gravity))
        world.contactListener_keepref = self._contact_listener()
        world.contactListener = world.contactListener_keepref
        self.game_over = False
        self.prev_shaping = None
        W, H, chunks = WORLD_W, WORLD_H, 11
        height = self.np_random.uniform(0, H / 2, size=(chunks + 1,))
        chunk_x = [W / (chunks - 1) * i for i in range(chunks)]
        self.helipad_x1 = chunk_x[chunks // 2 - 1]
        self.helipad_x2 = chunk_x[chunks // 2 + 1]
        self.helipad_y = H / 4
        height[chunks // 2 - 2 : chunks // 2 + 3] = self.helipad_y
        smooth_y = [0.33 * (height[i - 1] + height[i + 0] + height[i + 1]) for i in range(chunks)]
        self.moon = moon = world.CreateBody(d.ground)
        moon.CreateFixture(d.floor)
        self.sky_polys = []
        edge, shape = d.edge, d.edge_shape
        for i in range(chunks - 1):
            p1 = (chunk_x[i], smooth_y[i])
            p2 = (chunk_x[i + 1], smooth_y[i + 1])
            shape.vertex1, shape.vertex2 = p1, p2
            edge.shape = shape
            moon.CreateFixture(edge)
            self.sky_polys.append([p1, p2, (p2[0], H), (p1[0], H)])
        moon.color1 = moon.color2 = (0.0, 0.0, 0.0)
        self.lander = lander = world.CreateBody(d.hull_body)
        lander.CreateFixture(d.hull)
        lander.color1, lander.color2 = (128, 102, 230), (77, 77, 128)
        lander.ApplyForceToCenter(
            (
                self.np_random.uniform(-gll.INITIAL_RANDOM, gll.INITIAL_RANDOM),
                self.np_random.uniform(-gll.INITIAL_RANDOM, gll.INITIAL_RANDOM),
            ),
            True,
        )
        self.legs = []
        for body_def, joint in zip(d.leg_bodies, d.joints):  # the legs at -1, then +1
            leg = world.CreateBody(body_def)
            leg.CreateFixture(d.leg)
            leg.ground_contact = False
            leg.color1, leg.color2 = (128, 102, 230), (77, 77, 128)
            joint.bodyA, joint.bodyB = lander, leg
            joint.referenceAngle = leg.angle - lander.angle  # as pybox2d's revoluteJointDef(bodyA=, bodyB=) sets it
            leg.joint = world.CreateJoint(joint)
            self.legs.append(leg)
        self.drawlist = [lander] + self.legs
        m_power, s_power = self._engines(np.array([0, 0]) if self.continuous else 0)  # Gymnasium's step(noop)
        world.Step(1.0 / gll.FPS, 6 * 30, 2 * 30)
        return self._outputs(m_power, s_power)[0], {}

    def _reseed(self, seed: int | None) -> None:
        """Gymnasium's seeding of a reset: a new generator from ``seed`` (None: the generator goes on)."""
        gymnasium.Env.reset(self, seed=seed)

    def _contact_listener(self):
        """The listener of each episode's world: Gymnasium's (it sets the legs' ``ground_contact`` and
        ``game_over``)."""
        return gll.ContactDetector(self)

    def _set_mass(self) -> None:
        if self._mass_pending:
            self.lander.fixtures[0].density = DENSITY_SCALE * self.params["mass"]
            self.lander.ResetMassData()
            self._mass_pending = False

    def _throttle(self, action) -> tuple[float, float, float]:
        """(main power, side power, side direction) of an action, read as Gymnasium does."""
        if not self.continuous:
            a = int(action)
            return (1.0 if a == 2 else 0.0), (1.0 if a in (1, 3) else 0.0), float(a - 2)
        a = np.clip(action, -1, +1).astype(np.float64)
        m_power = float((np.clip(a[0], 0.0, 1.0) + 1.0) * 0.5) if a[0] > 0.0 else 0.0
        s_power = float(np.clip(np.abs(a[1]), 0.5, 1.0)) if np.abs(a[1]) > 0.5 else 0.0
        return m_power, s_power, float(np.sign(a[1]))

    def _engines(self, action) -> tuple[float, float]:
        """Gymnasium's engine impulses with this instance's powers; returns (m_power, s_power)."""
        if self._mass_pending:
            self._set_mass()
        m_power, s_power, direction = self._throttle(action)
        lander = self.lander
        angle = lander.angle
        tip0, tip1 = math.sin(angle), math.cos(angle)
        side0, side1 = -tip1, tip0
        u0, u1 = self._np_random.uniform(-1.0, +1.0, size=2).tolist()  # = Gymnasium's two scalar draws
        d0, d1 = u0 / gll.SCALE, u1 / gll.SCALE
        if m_power > 0.0:
            ox = tip0 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * d0) + side0 * d1
            oy = -tip1 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * d0) - side1 * d1
            p = lander.position
            pos = (p[0] + ox, p[1] + oy)
            power = MAIN_SCALE * self.params["main"]
            self._particle(3.5, pos, (ox * power * m_power, oy * power * m_power), m_power)
            lander.ApplyLinearImpulse((-ox * power * m_power, -oy * power * m_power), pos, True)
        if s_power > 0.0:
            ox = tip0 * d0 + side0 * (3 * d1 + direction * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            oy = -tip1 * d0 - side1 * (3 * d1 + direction * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            p = lander.position
            pos = (p[0] + ox - tip0 * 17 / gll.SCALE, p[1] + oy + tip1 * gll.SIDE_ENGINE_HEIGHT / gll.SCALE)
            power = SIDE_SCALE * self.params["side"]
            self._particle(0.7, pos, (ox * power * s_power, oy * power * s_power), s_power)
            lander.ApplyLinearImpulse((-ox * power * s_power, -oy * power * s_power), pos, True)
        return m_power, s_power

    def _particle(self, mass: float, pos, impulse, power: float) -> None:
        if self.render_mode is not None:  # decoration only, as in Gymnasium
            p = self._create_particle(mass, pos[0], pos[1], power)
            p.ApplyLinearImpulse(impulse, pos, True)

    def _outputs(self, m_power: float, s_power: float):
        """Gymnasium's state, reward and termination after a world step (scalar twin of :func:`outputs`)."""
        lander = self.lander
        pos, vel = lander.position, lander.linearVelocity
        state = [
            (pos.x - WORLD_W / 2) / (WORLD_W / 2),
            (pos.y - (self.helipad_y + gll.LEG_DOWN / gll.SCALE)) / (WORLD_H / 2),
            vel.x * (WORLD_W / 2) / gll.FPS,
            vel.y * (WORLD_H / 2) / gll.FPS,
            lander.angle,
            20.0 * lander.angularVelocity / gll.FPS,
            1.0 if self.legs[0].ground_contact else 0.0,
            1.0 if self.legs[1].ground_contact else 0.0,
        ]
        shaping = (
            -100 * math.sqrt(state[0] * state[0] + state[1] * state[1])
            - 100 * math.sqrt(state[2] * state[2] + state[3] * state[3])
            - 100 * abs(state[4])
            + 10 * state[6]
            + 10 * state[7]
        )
        reward = 0.0 if self.prev_shaping is None else shaping - self.prev_shaping
        self.prev_shaping = shaping
        reward = reward - m_power * 0.30 - s_power * 0.03
        terminated = False
        if self.game_over or abs(state[0]) >= 1.0:
            terminated, reward = True, -100.0
        if not lander.awake:
            terminated, reward = True, 100.0
        return np.array(state, dtype=np.float32), reward, terminated

    def step(self, action):
        if self.lander is None:
            raise RuntimeError("call reset() before step()")
        if not self.continuous and not self.action_space.contains(action):
            raise ValueError(f"{action!r} ({type(action)}) is not a valid action of {self.action_space}")
        if self.continuous:
            check_actions.box(action, (2,))
        m_power, s_power = self._engines(action)
        self.world.Step(1.0 / gll.FPS, 6 * 30, 2 * 30)
        state, reward, terminated = self._outputs(m_power, s_power)
        if self.render_mode == "human":
            self.render()
        return state, reward, terminated, False, {"params": dict(self.params)}
