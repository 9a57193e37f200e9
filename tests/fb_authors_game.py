"""The authors' Flappy Ball, ported line for line from their ``FlappyBird_4D.py`` (nnrg/ContextSkillFlappyBall).

Their ``Bird``, ``Pipe`` and ``Game`` without pygame, graphics, video or a network: the
network's ``predict`` becomes a callback from the observation to the two outputs. Only the
active task of the paper's runs is kept (task 4, the gap position), with their constants.
It shares nothing with ``envs/`` but the course drawing (the start height and the gap
centres in spawn order come from the episode's generator, as in the package), so the
default env can be checked against it step by step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from envs.flappy_ball.sim import draw_course

SCREENWIDTH = int(1.5 * 288)
SCREENHEIGHT = int(1.5 * 288)
GAME_PARAMS = {"MAX_TIME": 500, "PIPE_SPACING": 160, "PIPE_GAP": 130, "PIPE_WIDTH": 60, "BIRD_RADIUS": 14}


class Bird:
    def __init__(self, y0, lift, gravity, fwd_flap, drag):
        self.y = y0
        self.x = int(SCREENWIDTH * 0.2)
        self.rad = GAME_PARAMS["BIRD_RADIUS"]
        self.gravity, self.lift, self.fwd_flap, self.drag = gravity, lift, fwd_flap, drag
        self.VelY, self.MaxVelY, self.MinVelY = -5, 12, -12
        self.VelX, self.MaxVelX, self.MinVelX = 5, 12, 3
        self.pipeCount = 0
        self.hitCount = 0
        self.offScreenCount = 0

    def action(self, net_output):
        if net_output[0] > 0.0:
            self.VelY += self.lift
        if net_output[1] > 0.0:
            self.VelX += self.fwd_flap

    def clampVelY(self):
        if self.VelY > self.MaxVelY:
            self.VelY = self.MaxVelY
        elif self.VelY < self.MinVelY:
            self.VelY = self.MinVelY

    def clampVelX(self):
        if self.VelX > self.MaxVelX:
            self.VelX = self.MaxVelX
        elif self.VelX < self.MinVelX:
            self.VelX = self.MinVelX

    def update(self):
        self.VelY += self.gravity
        self.clampVelY()
        self.y += self.VelY
        self.VelX -= self.drag
        self.clampVelX()

    def updatePipeScore(self, pipes):
        for pipe in pipes:
            if (self.x - self.rad > (pipe.x + pipe.width)) and (pipe.passed is False):
                pipe.passed = True
                if pipe.hit_before is False:
                    self.pipeCount += 1
        return pipes

    def observe(self, pipes):
        closestPipe = None
        closestPipeDistX = 1e8
        for i in range(len(pipes)):
            d = (pipes[i].x + pipes[i].width) - self.x
            if (d < closestPipeDistX) and (d >= 0.0):
                closestPipe = pipes[i]
                closestPipeDistX = d
        return np.array(
            [
                self.y / SCREENHEIGHT,
                (self.VelY - self.MinVelY) / (self.MaxVelY - self.MinVelY),
                (self.VelX - self.MinVelX) / (self.MaxVelX - self.MinVelX),
                closestPipeDistX / SCREENWIDTH,
                closestPipe.top / SCREENHEIGHT,
                closestPipe.bottom / SCREENHEIGHT,
            ]
        )

    def offScreen(self):
        return (self.y + self.rad) > SCREENHEIGHT or (self.y - self.rad < 0)


class Pipe:
    def __init__(self, gap_center):
        self.gap = GAME_PARAMS["PIPE_GAP"]
        self.gap_center = gap_center
        self.top = self.gap_center - int(self.gap / 2)
        self.bottom = SCREENHEIGHT - (self.top + self.gap)
        self.x = SCREENWIDTH
        self.width = GAME_PARAMS["PIPE_WIDTH"]
        self.passed = False
        self.hit_before = False

    def hits(self, bird):
        rectX = [self.x, self.x]
        rectY = [0.0, self.top + self.gap]
        rectW = [self.width, self.width]
        rectH = [self.top, self.bottom]
        cx = bird.x
        cy = bird.y
        for p in range(2):
            rx, ry, rw, rh = rectX[p], rectY[p], rectW[p], rectH[p]
            testX = cx
            testY = cy
            if cx < rx:
                testX = rx
            elif cx > rx + rw:
                testX = rx + rw
            if cy < ry:
                testY = ry
            elif cy > ry + rh:
                testY = ry + rh
            distX = cx - testX
            distY = cy - testY
            distance = np.sqrt(distX**2 + distY**2)
            if distance < bird.rad - 1e-3:
                return True
        return False

    def update(self, bird):
        self.x -= bird.VelX

    def offScreen(self):
        return self.x + self.width <= 0


def game(
    policy: Callable[[np.ndarray, int], tuple[float, float]],
    rng: np.random.Generator,
    lift=-12.0,
    gravity=1.0,
    fwd_flap=5.0,
    drag=1.0,
) -> dict:
    """One episode of their ``Game`` loop; ``policy(obs, t)`` returns the two outputs (> 0 fires).

    Returns the totals and, per step, the observation the policy saw and the state after the step.
    """
    y0, gaps = draw_course(rng)
    gaps = iter(int(g) for g in gaps)
    agent = Bird(y0, lift, gravity, fwd_flap, drag)
    timeCount = 0
    pipes = []
    start = True
    done = False
    spacing = GAME_PARAMS["PIPE_SPACING"]
    seen, states = [], []
    while not done:
        if start:
            pipes.append(Pipe(next(gaps)))
            start = False
        elif SCREENWIDTH - (pipes[-1].x + pipes[-1].width) >= spacing:
            pipes.append(Pipe(next(gaps)))
        timeCount += 1
        if agent.offScreen():
            agent.y -= agent.VelY
            agent.offScreenCount += 1
            agent.hitCount += 5
            for pipe in pipes:
                if pipe.hit_before is False:
                    pipe.hit_before = True
        obs = agent.observe(pipes)
        seen.append(obs)
        agent.action(policy(obs, timeCount - 1))
        agent.update()
        for pipe in pipes:  # their loop: removing from the list it iterates skips the next pipe
            pipe.update(agent)
            if pipe.hits(agent):
                agent.hitCount += 1
                if pipe.hit_before is False:
                    pipe.hit_before = True
            if pipe.offScreen():
                pipes.remove(pipe)
        pipes = agent.updatePipeScore(pipes)
        states.append((agent.y, agent.VelY, agent.VelX, [p.x for p in pipes]))
        if timeCount >= GAME_PARAMS["MAX_TIME"]:
            done = True
    return {
        "pipes": agent.pipeCount,
        "hits": agent.hitCount,
        "offscreen": agent.offScreenCount,
        "obs": np.array(seen),
        "states": states,
    }
