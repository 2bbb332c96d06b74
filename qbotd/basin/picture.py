"""The basin map as a picture: one panel per start heading, and the share of headings admitted.

Top left, the x-y map of the fraction of start headings the criterion admits (white: none,
dark green: all); then one panel per heading, each cell a start coloured by its outcome
(admitted; settles too late; reverses; at the wheel limit; does not settle; faults: the
first that applies, in the criterion's order), the admitted region outlined in black,
the reference path in grey and its start x*(0) as a black dot. The legend names the
colours and the criterion. y points up. Written with Pillow (a declared dependency).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from qbotd.control.start_region import Criterion

__all__ = ["CATEGORIES", "categories", "picture_size", "write_png"]

CELL_PX = 8  # one start
PANEL_GAP_PX = 24  # room for a panel's title
MARGIN_PX = 12
LEGEND_W_PX = 330
CATEGORIES = (
    ("admitted", (46, 160, 67)),
    ("settles too late", (240, 200, 40)),
    ("reverses", (245, 130, 30)),
    ("at the wheel limit", (80, 120, 220)),
    ("does not settle", (215, 40, 40)),
    ("faults", (60, 20, 20)),
)


def categories(r: dict[str, np.ndarray], c: Criterion) -> np.ndarray:
    """Each start's category (an index into CATEGORIES), the first reason that applies."""
    out = np.zeros(r["converged"].shape, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        late = r["settle_time_s"] > c.max_settle_s
    tests = [
        ~r["converged"] & r["faulted"],
        ~r["converged"] & ~r["faulted"],
        late,
        r["reversing_fraction"] > c.max_reversing_fraction,
        r["saturated_fraction"] > c.max_saturated_fraction,
    ]
    for index, test in zip((5, 4, 1, 2, 3), tests, strict=True):
        out[(out == 0) & test] = index
    return out


def _layout(shape: tuple[int, int, int]) -> tuple[int, int, int, int]:
    """(panel width, panel height) in pixels, (columns, rows) of panels."""
    nx, ny, nth = shape
    pw, ph = nx * CELL_PX, ny * CELL_PX
    cols = max(1, math.ceil(math.sqrt(nth + 1)))
    rows = math.ceil((nth + 1) / cols)
    return pw, ph, cols, rows


def picture_size(shape: tuple[int, int, int]) -> tuple[int, int]:
    """(width, height) of the picture for a grid of ``shape`` (nx, ny, ntheta)."""
    pw, ph, cols, rows = _layout(shape)
    width = MARGIN_PX + cols * (pw + MARGIN_PX) + LEGEND_W_PX
    height = MARGIN_PX + rows * (ph + PANEL_GAP_PX + MARGIN_PX) + 2 * MARGIN_PX
    return width, max(height, 360)


def _panel_origin(index: int, shape: tuple[int, int, int]) -> tuple[int, int]:
    pw, ph, cols, _ = _layout(shape)
    row, col = divmod(index, cols)
    return MARGIN_PX + col * (pw + MARGIN_PX), MARGIN_PX + row * (ph + PANEL_GAP_PX + MARGIN_PX)


def _outline(draw: ImageDraw.ImageDraw, inside: np.ndarray, x0: int, y0: int) -> None:
    """Black lines on the cell edges between admitted and refused starts (and the border)."""
    nx, ny = inside.shape
    pad = np.zeros((nx + 2, ny + 2), dtype=bool)
    pad[1:-1, 1:-1] = inside
    for i in range(nx + 1):  # vertical edges between column i-1 and i
        for j in np.flatnonzero(pad[i, 1:-1] != pad[i + 1, 1:-1]).tolist():
            px, top = x0 + i * CELL_PX, y0 + (ny - 1 - j) * CELL_PX
            draw.line([(px, top), (px, top + CELL_PX)], fill=(0, 0, 0), width=2)
    for j in range(ny + 1):  # horizontal edges between row j-1 and j
        for i in np.flatnonzero(pad[1:-1, j] != pad[1:-1, j + 1]).tolist():
            py, left = y0 + (ny - j) * CELL_PX, x0 + i * CELL_PX
            draw.line([(left, py), (left + CELL_PX, py)], fill=(0, 0, 0), width=2)


def write_png(
    path: Path | str,
    axes: tuple[np.ndarray, np.ndarray, np.ndarray],
    results: dict[str, np.ndarray],
    criterion: Criterion,
    *,
    title: str,
    path_xy: np.ndarray,
) -> tuple[int, int]:
    """Draw the map; ``path_xy`` (N, 2) is the reference path. Returns (width, height)."""
    xs, ys, ths = axes
    shape = (len(xs), len(ys), len(ths))
    nx, ny, nth = shape
    size = picture_size(shape)
    image = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default(size=12)
    cat = categories(results, criterion)
    admitted = cat == 0
    step_x = float(xs[1] - xs[0]) if nx > 1 else 1.0
    step_y = float(ys[1] - ys[0]) if ny > 1 else 1.0

    def to_px(x0: int, y0: int, x: float, y: float) -> tuple[float, float]:
        cx = (x - xs[0]) / step_x + 0.5
        cy = (y - ys[0]) / step_y + 0.5
        return x0 + cx * CELL_PX, y0 + (ny - cy) * CELL_PX

    def reference(x0: int, y0: int) -> None:
        pts = [to_px(x0, y0, float(x), float(y)) for x, y in path_xy]
        draw.line(pts, fill=(120, 120, 120), width=1)
        sx, sy = pts[0]
        draw.ellipse([sx - 3, sy - 3, sx + 3, sy + 3], fill=(0, 0, 0))

    share = admitted.mean(axis=2)
    x0, y0 = _panel_origin(0, shape)
    for i in range(nx):
        for j in range(ny):
            g = int(255 - 200 * share[i, j])
            shade = (g, 255 - int(95 * share[i, j]), g)
            left, top = x0 + i * CELL_PX, y0 + (ny - 1 - j) * CELL_PX
            draw.rectangle([left, top, left + CELL_PX - 1, top + CELL_PX - 1], fill=shade)
    _outline(draw, share > 0.0, x0, y0)
    reference(x0, y0)
    draw.text((x0, y0 + ny * CELL_PX + 4), "share of headings admitted", fill=(0, 0, 0), font=font)
    for k in range(nth):
        x0, y0 = _panel_origin(k + 1, shape)
        for i in range(nx):
            for j in range(ny):
                left, top = x0 + i * CELL_PX, y0 + (ny - 1 - j) * CELL_PX
                colour = CATEGORIES[int(cat[i, j, k])][1]
                draw.rectangle([left, top, left + CELL_PX - 1, top + CELL_PX - 1], fill=colour)
        _outline(draw, admitted[:, :, k], x0, y0)
        reference(x0, y0)
        label = f"start heading {ths[k]:+.3f} rad ({math.degrees(ths[k]):+.0f} deg)"
        draw.text((x0, y0 + ny * CELL_PX + 4), label, fill=(0, 0, 0), font=font)
    lx, ly = size[0] - LEGEND_W_PX + MARGIN_PX, MARGIN_PX
    lines = [
        title,
        f"x {xs[0]:+.2f}..{xs[-1]:+.2f} m, y {ys[0]:+.2f}..{ys[-1]:+.2f} m, step {step_x:g} m",
        f"{nth} start headings; {int(admitted.sum())} of {admitted.size} starts admitted",
        "admitted: settles within "
        f"{criterion.max_settle_s:g} s,",
        f"  reverses on <= {100 * criterion.max_reversing_fraction:g} % of ticks,",
        f"  at the wheel limit on <= {100 * criterion.max_saturated_fraction:g} %",
    ]
    for text in lines:
        draw.text((lx, ly), text, fill=(0, 0, 0), font=font)
        ly += 16
    ly += 8
    for name, colour in CATEGORIES:
        draw.rectangle([lx, ly, lx + 12, ly + 12], fill=colour, outline=(0, 0, 0))
        draw.text((lx + 20, ly), name, fill=(0, 0, 0), font=font)
        ly += 18
    draw.line([(lx, ly + 8), (lx + 12, ly + 8)], fill=(0, 0, 0), width=2)
    draw.text((lx + 20, ly + 2), "admitted region's edge", fill=(0, 0, 0), font=font)
    draw.line([(lx, ly + 26), (lx + 12, ly + 26)], fill=(120, 120, 120), width=1)
    draw.text((lx + 20, ly + 20), "reference path; dot: x*(0)", fill=(0, 0, 0), font=font)
    image.save(path, format="PNG")
    return size
