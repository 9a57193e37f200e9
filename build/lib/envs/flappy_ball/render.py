"""Drawing Flappy Ball with pygame-ce: pipes (red once hit), the ball, counters, parameters."""

from __future__ import annotations

import os

import numpy as np

from envs.flappy_ball import sim as fb

SKY, PIPE, PIPE_HIT, BALL, TEXT = (135, 206, 235), (40, 160, 60), (200, 40, 40), (250, 200, 30), (20, 20, 20)


class FlappyBallRenderer:
    """Draws ball i of a :class:`~envs.flappy_ball.FlappyBallSim` to an array or a window."""

    def __init__(self, mode: str, fps: int):
        if mode == "rgb_array":
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        import pygame

        self.pygame = pygame
        pygame.display.init()
        pygame.font.init()
        self.mode, self.fps = mode, fps
        size = (fb.SCREEN, fb.SCREEN)
        self.surface = pygame.display.set_mode(size) if mode == "human" else pygame.Surface(size)
        self.font = pygame.font.Font(None, 20)
        self.clock = pygame.time.Clock()

    def draw(self, sim: fb.FlappyBallSim, i: int) -> np.ndarray | None:
        """Draw ball i's current frame; returns an (H, W, 3) uint8 array in rgb_array mode."""
        pg, surf = self.pygame, self.surface
        surf.fill(SKY)
        for x, top, hit in sim.visible_pipes(i):
            colour = PIPE_HIT if hit else PIPE
            pg.draw.rect(surf, colour, pg.Rect(round(x), 0, fb.PIPE_WIDTH, round(top)))
            bottom = top + fb.PIPE_GAP
            pg.draw.rect(surf, colour, pg.Rect(round(x), round(bottom), fb.PIPE_WIDTH, fb.SCREEN - round(bottom)))
        pg.draw.circle(surf, BALL, (fb.BALL_X, round(float(sim.y[i]))), fb.RADIUS)
        lines = [
            f"step {int(sim.t[i])}  pipes {int(sim.pipes[i])}  hits {int(sim.hits[i])}",
            "  ".join(f"{k} {float(v[i]):.2f}" for k, v in sim.params.items()),
        ]
        for row, text in enumerate(lines):
            surf.blit(self.font.render(text, True, TEXT), (6, 6 + 18 * row))
        if self.mode == "human":
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)).copy()

    def close(self) -> None:
        """Close the window."""
        self.pygame.display.quit()
