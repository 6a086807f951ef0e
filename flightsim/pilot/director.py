"""The flight-director window (pygame): what the person flying needs to see at a glance.

Left half, the attitude indicator: sky and ground split by the horizon, which the
aircraft's bank phi rotates and its pitch theta moves (``PX_PER_DEG`` per degree),
a pitch ladder every 5 deg, the fixed aircraft symbol, and the guidance's command bars
(magenta; the scripted pilot's guidance runs beside the person and is recorded):
the pitch bar ``(theta_cmd - theta) PX_PER_DEG`` above the centre, the bank bar
``(phi_cmd - phi) BANK_PX_PER_DEG`` to the right.

Right half, the formation view, looking forward along the tanker's track (orthographic,
``scale_px_per_ft``): the own aircraft is the white cross at the centre; with formation
errors d = (dx, dy, dz) (receiver less formation point, north/east/down) and the
formation offset (aft, right, below) of the tanker,

    formation point at   right = -dy,              up = dz
    tanker          at   right = -dy - right_ft,   up = dz + below_ft

drawn at (x, y) = centre + scale (right, -up): the green box (filled in formation) and the
orange tanker, held at the panel's edge (as a triangle) when beyond it. Below them, large
text: along-track distance to the point and the overtake (closure) rate ``vx``, the
height error and the climb rate relative to the tanker ``-vz``, the lateral error.

``render(surface, row)`` draws one frame's recorded row (``flightsim.fly._rows`` slots)
on any surface, so a test renders it under SDL's dummy video driver and reads pixels.
"""

from __future__ import annotations

import math

from flightsim.fly._rows import (AC_ALT_FT, AC_KCAS, AC_PHI_DEG, AC_THETA_DEG, FE_DX_FT, FE_DY_FT, FE_DZ_FT,
                                 FE_IN_FORMATION, FE_VX_FPS, FE_VZ_FPS, PC_PHI_CMD_DEG, PC_THETA_CMD_DEG)
from flightsim.pilot.devices import pygame_module

SIZE_PX = (960, 540)
PX_PER_DEG = 8.0                  # attitude indicator: pitch
BANK_PX_PER_DEG = 4.0             # command bar: bank error
SCALE_PX_PER_FT = 2.0             # formation view
DRAW_HZ = 20.0                    # window updates per second (the flight's frames between them: every)
SKY, GROUND, HORIZON = (40, 110, 200), (125, 85, 45), (255, 255, 255)
PANEL, OWN, POINT, TANKER, COMMAND, TEXT = (12, 14, 28), (255, 255, 255), (0, 220, 0), (255, 140, 0), \
    (255, 0, 255), (235, 235, 235)
TANKER_RADIUS_PX = 12


class Director:
    """The window (``open()`` makes it) and its drawing; ``every``: flight frames per update."""

    def __init__(self, aft_ft: float, right_ft: float, below_ft: float, dt_s: float,
                 scale_px_per_ft: float = SCALE_PX_PER_FT) -> None:
        self.pg = pygame_module()
        self.right_ft, self.below_ft, self.aft_ft = right_ft, below_ft, aft_ft
        self.scale = scale_px_per_ft
        self.every = max(1, int(round(1.0 / (DRAW_HZ * dt_s))))
        self.screen = None
        self.pg.font.init()
        self.font = self.pg.font.Font(None, 34)
        self.small = self.pg.font.Font(None, 22)

    def open(self, title: str = "flightsim: flight director") -> None:
        pg = self.pg
        pg.display.init()
        self.screen = pg.display.set_mode(SIZE_PX)
        pg.display.set_caption(title)

    def show(self, row) -> None:
        self.render(self.screen, row)
        self.pg.display.flip()

    def close(self) -> None:
        if self.screen is not None:
            self.pg.display.quit()
            self.screen = None

    # -- geometry (also what a test checks the pixels against)
    def formation_centre_px(self) -> tuple[float, float]:
        w, h = SIZE_PX
        return 0.75 * w, 0.42 * h

    def tanker_px(self, dy_ft: float, dz_ft: float) -> tuple[float, float]:
        """Where the tanker is drawn (unclamped) for lateral and vertical errors dy, dz."""
        cx, cy = self.formation_centre_px()
        return cx + self.scale * (-dy_ft - self.right_ft), cy - self.scale * (dz_ft + self.below_ft)

    def point_px(self, dy_ft: float, dz_ft: float) -> tuple[float, float]:
        cx, cy = self.formation_centre_px()
        return cx + self.scale * -dy_ft, cy - self.scale * dz_ft

    # -- drawing
    def render(self, surf, row) -> None:
        self._adi(surf, row[AC_THETA_DEG], row[AC_PHI_DEG], row[PC_THETA_CMD_DEG], row[PC_PHI_CMD_DEG])
        self._formation(surf, row)

    def _adi(self, surf, theta, phi, theta_cmd, phi_cmd) -> None:
        pg = self.pg
        w, h = SIZE_PX
        half = pg.Rect(0, 0, w // 2, h)
        cx, cy = half.centerx, 0.42 * h
        s, c = math.sin(math.radians(phi)), math.cos(math.radians(phi))
        dx, dy = c, -s                      # along the horizon (bank right: it rises to the right)
        nx, ny = s, c                       # toward the ground
        hx, hy = cx + theta * PX_PER_DEG * nx, cy + theta * PX_PER_DEG * ny
        L = 2.0 * w
        surf.fill(SKY, half)
        ground = [(hx - L * dx, hy - L * dy), (hx + L * dx, hy + L * dy),
                  (hx + L * dx + L * nx, hy + L * dy + L * ny), (hx - L * dx + L * nx, hy - L * dy + L * ny)]
        clip = surf.get_clip()
        surf.set_clip(half)
        pg.draw.polygon(surf, GROUND, ground)
        pg.draw.line(surf, HORIZON, ground[0], ground[1], 3)
        for p in range(-20, 25, 5):
            if p == 0:
                continue
            px, py = hx - p * PX_PER_DEG * nx, hy - p * PX_PER_DEG * ny
            half_len = 40 if p % 10 == 0 else 20
            pg.draw.line(surf, HORIZON, (px - half_len * dx, py - half_len * dy),
                         (px + half_len * dx, py + half_len * dy), 2)
        # command bars, then the fixed aircraft symbol
        by = cy - (theta_cmd - theta) * PX_PER_DEG
        bx = cx + (phi_cmd - phi) * BANK_PX_PER_DEG
        pg.draw.line(surf, COMMAND, (cx - 90, by), (cx + 90, by), 4)
        pg.draw.line(surf, COMMAND, (bx, cy - 90), (bx, cy + 90), 4)
        pg.draw.lines(surf, (255, 220, 0), False, [(cx - 70, cy), (cx - 25, cy), (cx - 12, cy + 12), (cx, cy),
                                                    (cx + 12, cy + 12), (cx + 25, cy), (cx + 70, cy)], 5)
        surf.set_clip(clip)
        surf.blit(self.small.render(f"pitch {theta:+5.1f}  bank {phi:+5.1f} deg", True, TEXT), (12, h - 60))

    def _formation(self, surf, row) -> None:
        pg = self.pg
        w, h = SIZE_PX
        panel = pg.Rect(w // 2, 0, w - w // 2, h)
        view = pg.Rect(w // 2 + 10, 10, panel.width - 20, int(0.84 * h) - 20)
        surf.fill(PANEL, panel)
        pg.draw.rect(surf, (60, 60, 80), view, 1)
        cx, cy = self.formation_centre_px()
        dxe, dye, dze = row[FE_DX_FT], row[FE_DY_FT], row[FE_DZ_FT]
        inside = row[FE_IN_FORMATION] > 0.5
        clip = surf.get_clip()
        surf.set_clip(view)
        pg.draw.line(surf, (50, 50, 70), (view.left, cy), (view.right, cy), 1)
        pg.draw.line(surf, (50, 50, 70), (cx, view.top), (cx, view.bottom), 1)
        px, py = self.point_px(dye, dze)
        box = pg.Rect(0, 0, 28, 28)
        box.center = (round(px), round(py))
        pg.draw.rect(surf, POINT, box, 0 if inside else 3)
        tx, ty = self.tanker_px(dye, dze)
        r = TANKER_RADIUS_PX
        m = r + 4
        if view.left + m <= tx <= view.right - m and view.top + m <= ty <= view.bottom - m:
            # the tanker from behind: fuselage, wings, fin
            pg.draw.line(surf, TANKER, (tx - 5 * r, ty + 3), (tx + 5 * r, ty + 3), 5)
            pg.draw.line(surf, TANKER, (tx, ty), (tx, ty - 2.5 * r), 5)
            pg.draw.circle(surf, TANKER, (round(tx), round(ty)), r)
        else:                               # off the view: a triangle at its edge, pointing at it
            ex = min(max(tx, view.left + m), view.right - m)
            ey = min(max(ty, view.top + m), view.bottom - m)
            a = math.atan2(ty - cy, tx - cx)
            tip = (ex + r * math.cos(a), ey + r * math.sin(a))
            left = (ex + r * math.cos(a + 2.5), ey + r * math.sin(a + 2.5))
            right = (ex + r * math.cos(a - 2.5), ey + r * math.sin(a - 2.5))
            pg.draw.polygon(surf, TANKER, [tip, left, right])
        pg.draw.line(surf, OWN, (cx - 16, cy), (cx + 16, cy), 3)
        pg.draw.line(surf, OWN, (cx, cy - 16), (cx, cy + 16), 3)
        surf.set_clip(clip)
        # the numbers: along track (behind the point negative), height (low positive), lateral
        where = "behind" if dxe < 0 else "ahead"
        lines = (f"point {abs(dxe):5.0f} ft {where}   overtake {row[FE_VX_FPS]:+5.1f} ft/s",
                 f"{'low ' if dze > 0 else 'high'} {abs(dze):4.0f} ft   climb vs tanker {-row[FE_VZ_FPS]:+5.1f} ft/s",
                 f"{'left ' if dye < 0 else 'right'} {abs(dye):4.0f} ft   {row[AC_KCAS]:4.0f} KCAS  "
                 f"{row[AC_ALT_FT]:6.0f} ft")
        y = view.bottom + 6
        for text in lines:
            surf.blit(self.font.render(text, True, POINT if inside else TEXT), (view.left, y))
            y += 28
