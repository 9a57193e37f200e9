"""A Box2D body's state read and its impulses applied through the body's own memory, in compiled loops.

pybox2d reads each field of a body through SWIG, and each read of a vector makes a new Python object.
For the batched lander that was more of a step's cost than the arithmetic around it. Box2D 2.3's
``b2Body`` keeps its state in plain fields: the transform, the sweep, the velocities, the inverse mass and
inertia, the flags. So the compiled loops here read them at the body's address. They also apply an impulse
as ``b2Body::ApplyLinearImpulse`` does, inline in Box2D's header: the same float32 operations in the same
order. A world still steps through pybox2d (``world.Step``).

The field offsets are those of Box2D 2.3's ``b2Body.h`` on a 64-bit build. :func:`available` checks them
against pybox2d's own reads and impulses on a probe body, bit for bit, once per process; where they differ
(another Box2D build), the batched lander keeps pybox2d's calls.
"""

from __future__ import annotations

import functools

import Box2D
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# b2Body's fields, in 4-byte words from the body's address (Box2D 2.3, b2Body.h):
# m_type (0), m_flags (uint16 at byte 4), m_islandIndex (2), m_xf.p (3, 4), m_xf.q (5, 6),
# m_sweep: localCenter (7, 8), c0 (9, 10), c (11, 12), a0 (13), a (14), alpha0 (15),
# m_linearVelocity (16, 17), m_angularVelocity (18), m_force (19, 20), m_torque (21), pointers (22-35),
# m_mass (36), m_invMass (37), m_I (38), m_invI (39), dampings and gravity scale (40-42), m_sleepTime (43)
_TYPE, _FLAGS_HALF, _PX, _PY, _CX, _CY, _ANGLE, _VX, _VY, _W, _INV_MASS, _INV_I, _SLEEP = (
    0, 2, 3, 4, 11, 12, 14, 16, 17, 18, 37, 39, 43
)  # fmt: skip
_WORDS = 44
_DYNAMIC, _AWAKE = 2, 0x0002  # b2_dynamicBody; b2Body::e_awakeFlag


@intrinsic
def _pointer(typingctx, address):
    """The integer ``address`` as a ``void*`` (for ``numba.carray``)."""
    sig = types.voidptr(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@numba.njit(cache=True)
def _words(address):
    return numba.carray(_pointer(address), (_WORDS,), np.float32)


@numba.njit(cache=True)
def _halves(address):
    return numba.carray(_pointer(address), (4,), np.uint16)


@numba.njit(cache=True)
def _apply(address, ix, iy, px, py):
    """``b2Body::ApplyLinearImpulse(b2Vec2(ix, iy), b2Vec2(px, py), true)``, the doubles rounded to float32 as
    SWIG rounds them."""
    f, h = _words(address), _halves(address)
    if numba.carray(_pointer(address), (_WORDS,), np.int32)[_TYPE] != _DYNAMIC:
        return
    if (h[_FLAGS_HALF] & _AWAKE) == 0:  # SetAwake(true)
        h[_FLAGS_HALF] = h[_FLAGS_HALF] | _AWAKE
        f[_SLEEP] = np.float32(0.0)
    ix, iy, px, py = np.float32(ix), np.float32(iy), np.float32(px), np.float32(py)
    inv_mass, inv_i = f[_INV_MASS], f[_INV_I]
    f[_VX] = f[_VX] + inv_mass * ix
    f[_VY] = f[_VY] + inv_mass * iy
    f[_W] = f[_W] + inv_i * ((px - f[_CX]) * iy - (py - f[_CY]) * ix)


@numba.njit(cache=True)
def apply_impulses(addresses, impulses):
    """Each body ``addresses[k]`` gets ``impulses[k] = (main ix, iy, px, py, side ix, iy, px, py)``, main then
    side; a NaN ``ix`` is an engine that does not fire (the rows of the batched lander's impulse pass)."""
    for k in range(addresses.shape[0]):
        if impulses[k, 0] == impulses[k, 0]:
            _apply(addresses[k], impulses[k, 0], impulses[k, 1], impulses[k, 2], impulses[k, 3])
        if impulses[k, 4] == impulses[k, 4]:
            _apply(addresses[k], impulses[k, 4], impulses[k, 5], impulses[k, 6], impulses[k, 7])


@numba.njit(cache=True)
def read_states(addresses, raw):
    """``raw[k, :6]`` = position x, y, linear velocity x, y, angle, angular velocity of body ``addresses[k]``
    (as pybox2d reads them: float32 fields as doubles), ``raw[k, 9]`` = 1.0 if it is awake, else 0.0."""
    for k in range(addresses.shape[0]):
        f, h = _words(addresses[k]), _halves(addresses[k])
        raw[k, 0], raw[k, 1] = f[_PX], f[_PY]
        raw[k, 2], raw[k, 3] = f[_VX], f[_VY]
        raw[k, 4], raw[k, 5] = f[_ANGLE], f[_W]
        raw[k, 9] = 1.0 if (h[_FLAGS_HALF] & _AWAKE) != 0 else 0.0


def address(body) -> int:
    """The address of a pybox2d body's ``b2Body``."""
    return int(body.this)


def _swig_state(body) -> tuple:
    p, v = body.position, body.linearVelocity
    return p.x, p.y, v.x, v.y, body.angle, body.angularVelocity, body.awake


@functools.cache
def available(trials: int = 200) -> bool:
    """Whether this Box2D build lays ``b2Body`` out as Box2D 2.3 does. On two probe bodies (asleep, rotated,
    moving, their centre of mass off their origin), the reads must equal pybox2d's, and ``trials`` random
    impulses, applied here to one and through pybox2d to the other, must leave the two bit for bit equal."""
    try:
        rng = np.random.default_rng(0)
        world = Box2D.b2World(gravity=(0, -10))
        bodies = []
        for _ in range(2):
            body = world.CreateDynamicBody(position=(3.25, -1.5), angle=0.375)
            body.CreatePolygonFixture(box=(0.7, 0.4, (0.3, -0.2), 0.0), density=2.5)  # centre of mass != origin
            body.linearVelocity, body.angularVelocity = (0.125, -2.0), 0.5
            body.awake = False  # the first impulse must wake it (and zero its velocities, as Box2D does)
            bodies.append(body)
        ours, theirs = bodies
        addresses = np.array([address(ours)], dtype=np.int64)
        raw = np.zeros((1, 10))
        for t in range(trials):
            row = rng.normal(size=(1, 8)) * [3.0, 3.0, 5.0, 5.0, 0.5, 0.5, 5.0, 5.0]
            if t % 3 == 1:
                row[0, 0] = np.nan
            apply_impulses(addresses, row)
            for j in (0, 4):
                if row[0, j] == row[0, j]:
                    theirs.ApplyLinearImpulse(tuple(row[0, j : j + 2]), tuple(row[0, j + 2 : j + 4]), True)
            read_states(addresses, raw)
            mine = (*raw[0, :6], raw[0, 9] > 0)
            if mine != _swig_state(ours) or mine != _swig_state(theirs):
                return False
        return True
    except Exception:  # noqa: BLE001 (any failure: keep pybox2d's calls)
        return False
