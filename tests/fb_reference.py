"""A plain-Python Flappy Ball written straight from the domain's rules (docs/domains/flappy-ball.md).

One ball, a list of pipe dicts, the seven sub-steps in order, a hand-written
closest-point test. It shares nothing with envs/ but the course drawing, so the
pymunk simulator can be checked against it step by step.
"""

from __future__ import annotations

import numpy as np

from envs.flappy_ball.sim import draw_course


def overlaps(cx: float, cy: float, r: float, x0: float, y0: float, x1: float, y1: float) -> bool:
    """Closest-point distance from the circle centre to the rectangle < r."""
    px, py = min(max(cx, x0), x1), min(max(cy, y0), y1)
    return (cx - px) ** 2 + (cy - py) ** 2 < r * r


class ReferenceBall:
    def __init__(self, rng: np.random.Generator, flap=-12.0, fwd=5.0, gravity=1.0, drag=1.0):
        self.y, gaps = draw_course(rng)
        self.gaps = list(gaps)
        self.vy, self.vx, self.last_dy = -5.0, 5.0, 0.0
        self.flap, self.fwd, self.gravity, self.drag = flap, fwd, gravity, drag
        self.pipes: list[dict] = []
        self.made = 0
        self.travel = 0.0
        self.hits = self.score = 0
        self.t = 0
        self._pre()

    def _pre(self):
        # 1. spawn: first pipe at 432; next when last right edge is 160 from the screen edge,
        #    at its track position (the spec's recommended fix).
        if not self.pipes and self.made == 0 or self.pipes and 432 - (self.pipes[-1]["x"] + 60) >= 160:
            top = self.gaps[self.made] - 65
            self.pipes.append({"x": 432 + 220 * self.made - self.travel, "top": top, "hit": False, "passed": False})
            self.made += 1
        # 2. off-screen
        if self.y + 14 > 432 or self.y - 14 < 0:
            self.hits += 5
            self.y -= self.last_dy
            for p in self.pipes:
                p["hit"] = True

    def observe(self) -> np.ndarray:
        ahead = [p for p in self.pipes if p["x"] + 60 >= 86]
        p = min(ahead, key=lambda q: q["x"])
        return np.array(
            [
                self.y / 432,
                (self.vy + 12) / 24,
                (self.vx - 3) / 9,
                (p["x"] + 60 - 86) / 432,
                p["top"] / 432,
                (432 - p["top"] - 130) / 432,
            ],
            dtype=np.float32,
        )

    def step(self, flap: bool, fwd: bool) -> None:
        # 3-4. act and physics
        if flap:
            self.vy += self.flap
        if fwd:
            self.vx += self.fwd
        self.vy = min(max(self.vy + self.gravity, -12.0), 12.0)
        self.y += self.vy
        self.last_dy = self.vy
        self.vx = min(max(self.vx - self.drag, 3.0), 12.0)
        # 5. move and collide
        self.travel += self.vx
        for p in self.pipes:
            p["x"] -= self.vx
            top_rect = (p["x"], 0.0, p["x"] + 60, p["top"])
            bottom_rect = (p["x"], p["top"] + 130, p["x"] + 60, 432.0)
            if overlaps(86, self.y, 14, *top_rect) or overlaps(86, self.y, 14, *bottom_rect):
                self.hits += 1
                p["hit"] = True
        # 6. remove (without skipping the next pipe: the spec's fix)
        self.pipes = [p for p in self.pipes if p["x"] + 60 > 0]
        # 7. pass
        for p in self.pipes:
            if not p["passed"] and 86 - 14 > p["x"] + 60:
                p["passed"] = True
                self.score += 0 if p["hit"] else 1
        self.t += 1
        if self.t < 500:
            self._pre()
