"""Pure, seeded heightmap generators: one function per terrain kind.

Every generator maps a `TerrainSpec` to a float32 array of shape `spec.shape` (rows along y, columns
along x) holding elevations in metres inside [0, spec.height_scale], with the minimum at 0. They use only
numpy and a generator seeded from (spec.seed, kind), so the same spec gives a bitwise-identical map.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numba
import numpy as np


class GridSpec(Protocol):
    """What a generator reads of a terrain description (terrains.spec.TerrainSpec is one): metres, a seed."""

    @property
    def kind(self) -> str: ...
    @property
    def size_x(self) -> float: ...
    @property
    def size_y(self) -> float: ...
    @property
    def cell_size(self) -> float: ...
    @property
    def height_scale(self) -> float: ...
    @property
    def seed(self) -> int: ...

    @property
    def shape(self) -> tuple[int, int]: ...

    def resolved_params(self) -> dict[str, float]: ...


Heightmap = np.ndarray
"""float32 array (ny, nx) of elevations in metres."""


class ParamChecks(NamedTuple):
    """Parameter ranges shared by several kinds (the fields of `Generator` of the same names)."""

    positive: tuple[str, ...] = ()
    non_negative: tuple[str, ...] = ()
    ordered: tuple[tuple[str, str], ...] = ()
    below: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Generator:
    """A generator function, its default shape parameters (names and units in its docstring) and the
    ranges outside which the parameters would give a meaningless or non-finite map.

    Attributes:
        positive: parameters that must be > 0 (wavelengths, radii, ramp lengths: divisors).
        non_negative: parameters that must be >= 0 (standard deviations, heights, densities).
        ordered: (low, high) parameter pairs that need low <= high.
        below: (name, bound) pairs: the parameter must be < bound (angles in degrees below 90).
        route: (start x, start y, goal x, goal y), metres, of the one start and goal the kind's layout is
            built around; None when any start and goal will do.
    """

    fn: Callable[[GridSpec, dict[str, float], np.random.Generator], np.ndarray]
    defaults: dict[str, float]
    positive: tuple[str, ...] = ()
    non_negative: tuple[str, ...] = ()
    ordered: tuple[tuple[str, str], ...] = ()
    below: tuple[tuple[str, float], ...] = ()
    route: tuple[float, float, float, float] | None = None

    def check(self, params: dict[str, float]) -> str | None:
        """A one-line description of the first parameter out of range in `params` (resolved), or None."""
        for name in self.positive:
            if not params[name] > 0:
                return f"parameter {name!r} must be positive, got {params[name]!r}"
        for name in self.non_negative:
            if not params[name] >= 0:
                return f"parameter {name!r} must be non-negative, got {params[name]!r}"
        for low, high in self.ordered:
            if not params[low] <= params[high]:
                return f"parameter {low!r} ({params[low]!r}) must not exceed {high!r} ({params[high]!r})"
        for name, bound in self.below:
            if not params[name] < bound:
                return f"parameter {name!r} must be below {bound!r}, got {params[name]!r}"
        return None


def _rng(spec: GridSpec) -> np.random.Generator:
    return np.random.default_rng([spec.seed, zlib.crc32(spec.kind.encode())])


def _axes(spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """World x of every column and y of every row, in metres."""
    ny, nx = spec.shape
    return np.linspace(-spec.size_x / 2, spec.size_x / 2, nx), np.linspace(-spec.size_y / 2, spec.size_y / 2, ny)


def _grid(spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """World x (columns) and y (rows) coordinates of every sample, in metres."""
    return np.meshgrid(*_axes(spec))


def undulation(
    spec: GridSpec,
    rng: np.random.Generator,
    std: float,
    wavelength_min: float,
    wavelength_max: float,
    n_modes: int = 8,
) -> np.ndarray:
    """Smooth rolling topography: a sum of plane waves with random direction, wavelength and phase.

    Args:
        std: standard deviation of the resulting elevation (metres).
        wavelength_min, wavelength_max: wavelength range of the waves (metres).
        n_modes: number of plane waves.
    """
    ny, nx = spec.shape
    heading = rng.uniform(0, np.pi, n_modes)
    wavelength = rng.uniform(wavelength_min, wavelength_max, n_modes)
    phase = rng.uniform(0, 2 * np.pi, n_modes)
    weight = rng.uniform(0.5, 1.0, n_modes)
    h = np.zeros((ny, nx))
    _add_waves(h, *_axes(spec), np.cos(heading), np.sin(heading), wavelength, phase, weight)
    # The std of a sum of independent sines with weights w is sqrt(sum w^2 / 2).
    return h * (std / np.sqrt(np.sum(weight**2) / 2))


@numba.njit(nogil=True, cache=True)
def _add_waves(
    h: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
    wavelength: np.ndarray,
    phase: np.ndarray,
    weight: np.ndarray,
) -> None:
    """h[i, j] += sum_k weight_k sin(2 pi (x_j cos_k + y_i sin_k) / wavelength_k + phase_k), each wave split
    as sin(a + b) = sin a cos b + cos a sin b so that only 1-D sines are taken (equal to the direct sum to
    float64 rounding)."""
    nx, ny = xs.shape[0], ys.shape[0]
    sin_x, cos_x, sin_y, cos_y = np.empty(nx), np.empty(nx), np.empty(ny), np.empty(ny)
    for k in range(cos.shape[0]):
        for j in range(nx):
            a = 2 * np.pi * xs[j] * cos[k] / wavelength[k] + phase[k]
            sin_x[j], cos_x[j] = np.sin(a), np.cos(a)
        for i in range(ny):
            b = 2 * np.pi * ys[i] * sin[k] / wavelength[k]
            sin_y[i], cos_y[i] = np.sin(b), np.cos(b)
        for i in range(ny):
            for j in range(nx):
                h[i, j] += weight[k] * (sin_x[j] * cos_y[i] + cos_x[j] * sin_y[i])


def smooth_noise(spec: GridSpec, rng: np.random.Generator, std: float, correlation: float) -> np.ndarray:
    """Gaussian random field: white noise low-passed with a Gaussian of width `correlation` (metres),
    rescaled to standard deviation `std` (metres)."""
    ny, nx = spec.shape
    white = rng.standard_normal((ny, nx))
    ky = np.fft.fftfreq(ny, d=spec.cell_size)
    kx = np.fft.rfftfreq(nx, d=spec.cell_size)
    k2 = ky[:, None] ** 2 + kx[None, :] ** 2
    field = np.fft.irfft2(np.fft.rfft2(white) * np.exp(-2 * (np.pi * correlation) ** 2 * k2), s=(ny, nx))
    return field * (std / max(field.std(), 1e-12))


def stamp_rocks(
    spec: GridSpec,
    rng: np.random.Generator,
    h: np.ndarray,
    count: int,
    radius: tuple[float, float],
    height: tuple[float, float],
    clear: tuple[tuple[float, float, float], ...] = (),
) -> None:
    """Place `count` rocks on `h` in place. Each rock is a rotated elliptic dome whose top is `height`
    (metres, uniform in the range) above the ground at its centre; semi-axes are uniform in `radius`
    (metres) and elongated up to 1.8:1. Rocks merge with the ground and each other by maximum, in the order
    drawn. `clear`: (x, y, r) discs, metres, that no rock reaches into; a rock drawn there is left out (its
    random numbers are still drawn, so the other rocks stay where they are).

    All rocks are drawn and shaped at once (their domes do not depend on `h`), then merged one by one
    (`_merge_rocks`): the same numbers as stamping each rock with numpy in turn, computed in the same order.
    """
    for name, (low, high) in (("radius", radius), ("height", height)):
        if not (np.isfinite(high - low) and high >= low):  # what Generator.uniform would refuse
            raise ValueError(f"rock {name} range must be finite with low <= high, got ({low}, {high})")
    ny, nx = spec.shape
    cell = spec.cell_size

    def uniform(column: np.ndarray, low: float, high: float) -> np.ndarray:
        return low + (high - low) * column  # Generator.uniform's own formula on its next double

    draws = rng.random((count, 7))  # each rock's seven uniform draws, in the order one rock made them
    cx, cy = uniform(draws[:, 0], 0.0, nx - 1.0), uniform(draws[:, 1], 0.0, ny - 1.0)
    a = uniform(draws[:, 2], *radius) / cell
    b = a / uniform(draws[:, 3], 1.0, 1.8)
    top = uniform(draws[:, 4], *height)
    angle = uniform(draws[:, 5], 0.0, np.pi)
    sharpness = uniform(draws[:, 6], 0.5, 1.0)
    x, y = cx * cell - spec.size_x / 2, cy * cell - spec.size_y / 2
    keep = np.ones(count, dtype=bool)
    for px, py, r_clear in clear:
        keep &= ~(np.hypot(x - px, y - py) < r_clear + a * cell)
    windows, offsets, q = _rock_windows(cx, cy, a, b, np.cos(angle), np.sin(angle), keep, nx, ny)
    sizes = np.diff(offsets)
    dome = np.repeat(top, sizes) * np.clip(q, 0.0, None) ** np.repeat(sharpness, sizes)
    base_row = np.clip(np.rint(cy), 0, ny - 1).astype(np.int64)  # the ground at the centre (round half to even)
    base_col = np.clip(np.rint(cx), 0, nx - 1).astype(np.int64)
    _merge_rocks(h, windows, offsets, q, dome, base_row, base_col)


@numba.njit(nogil=True, cache=True)
def _rock_windows(cx: np.ndarray, cy: np.ndarray, a: np.ndarray, b: np.ndarray, cos: np.ndarray, sin: np.ndarray,
                  keep: np.ndarray, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Each rock's window of cells and dome shape: windows[k] = (r0, r1, c0, c1), rows r0..r1-1 and columns
    c0..c1-1 (empty for a rock not kept or off the map); offsets[k]:offsets[k+1] its cells, row-major, in `q`,
    q = 1 - (u / a)^2 - (v / b)^2 with (u, v) the cell's offset from the centre in the rock's axes (cells)."""
    n = cx.shape[0]
    windows = np.zeros((n, 4), dtype=np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    for k in range(n):
        r = int(np.ceil(a[k])) + 1
        c0, c1 = max(int(cx[k]) - r, 0), min(int(cx[k]) + r + 1, nx)
        r0, r1 = max(int(cy[k]) - r, 0), min(int(cy[k]) + r + 1, ny)
        if keep[k] and c0 < c1 and r0 < r1:
            windows[k] = (r0, r1, c0, c1)
        offsets[k + 1] = offsets[k] + (windows[k, 1] - windows[k, 0]) * (windows[k, 3] - windows[k, 2])
    q = np.empty(offsets[n])
    for k in range(n):
        r0, r1, c0, c1 = windows[k]
        i = offsets[k]
        for row in range(r0, r1):
            dy = row - cy[k]
            for col in range(c0, c1):
                dx = col - cx[k]
                u = dx * cos[k] + dy * sin[k]
                v = -dx * sin[k] + dy * cos[k]
                ua, vb = u / a[k], v / b[k]
                q[i] = 1.0 - ua * ua - vb * vb
                i += 1
    return windows, offsets, q


@numba.njit(nogil=True, cache=True)
def _merge_rocks(h: np.ndarray, windows: np.ndarray, offsets: np.ndarray, q: np.ndarray, dome: np.ndarray,
                 base_row: np.ndarray, base_col: np.ndarray) -> None:  # fmt: skip
    """Rock by rock, in order: h = max(h, ground at the rock's centre + dome) where q > 0 (`_rock_windows`);
    each rock stands on the ground as the rocks before it left it."""
    for k in range(windows.shape[0]):
        r0, r1, c0, c1 = windows[k]
        if r0 == r1:
            continue
        base = h[base_row[k], base_col[k]]
        i = offsets[k]
        for row in range(r0, r1):
            for col in range(c0, c1):
                if q[i] > 0:
                    h[row, col] = max(h[row, col], base + dome[i])
                i += 1


def stamp_slabs(
    spec: GridSpec, rng: np.random.Generator, h: np.ndarray, count: int, height: tuple[float, float], ramp: float
) -> None:
    """Add `count` rotated rectangular slabs (2-5 m by 1-3 m, `height` metres tall) with linear ramps of
    horizontal length `ramp` metres on every edge, the concrete kind's ramps and platforms."""
    xx, yy = _grid(spec)
    for _ in range(count):
        cx = rng.uniform(-spec.size_x / 2, spec.size_x / 2)
        cy = rng.uniform(-spec.size_y / 2, spec.size_y / 2)
        half_l, half_w = rng.uniform(1.0, 2.5), rng.uniform(0.5, 1.5)
        angle = rng.uniform(0, np.pi)
        top = rng.uniform(*height)
        u = np.abs((xx - cx) * np.cos(angle) + (yy - cy) * np.sin(angle)) - half_l
        v = np.abs(-(xx - cx) * np.sin(angle) + (yy - cy) * np.cos(angle)) - half_w
        inside = 1.0 - np.clip(np.maximum(u, v) / ramp, 0.0, 1.0)
        h += top * inside


def stamp_hills(
    spec: GridSpec,
    rng: np.random.Generator,
    h: np.ndarray,
    count: int,
    height: tuple[float, float],
    slope_deg: tuple[float, float],
    elongation: tuple[float, float],
) -> None:
    """Add `count` smooth hills to `h` in place: rotated anisotropic Gaussians whose steepest flank has a
    slope uniform in `slope_deg` (degrees), `height` metres tall (uniform in the range), elongated along a
    random axis by a factor uniform in `elongation` (a ridge at 3-4). Hills add up where they overlap.

    A Gaussian of height H and width sigma is steepest at r = sigma, with slope H / sigma * exp(-1/2); sigma
    across the hill is set from the drawn slope. Whether a car climbs a flank is a matter of friction: on a
    slope of angle theta a 4WD car holds only while mu > tan(theta) (0.4: 21.8 degrees, 0.9: 42.0 degrees).
    """
    hills = np.empty((count, 7))
    for k in range(count):
        cx = rng.uniform(-spec.size_x / 2, spec.size_x / 2)
        cy = rng.uniform(-spec.size_y / 2, spec.size_y / 2)
        top = rng.uniform(*height)
        sigma = top * np.exp(-0.5) / np.tan(np.radians(rng.uniform(*slope_deg)))
        sigma_long = sigma * rng.uniform(*elongation)
        angle = rng.uniform(0, np.pi)
        hills[k] = (cx, cy, top, sigma, sigma_long, np.cos(angle), np.sin(angle))
    _add_hills(h, *_axes(spec), hills)


HILL_CUTOFF = -40.0
"""A hill adds nothing where its Gaussian's exponent is below this (e^-40 = 4e-18 of its height, far below
float32 resolution of any elevation): the cells outside that ellipse's bounding box are never visited."""


@numba.njit(nogil=True, cache=True)
def _add_hills(h: np.ndarray, xs: np.ndarray, ys: np.ndarray, hills: np.ndarray) -> None:
    """h[i, j] += sum_k top_k exp(-(u^2 / sigma_long_k^2 + v^2 / sigma_k^2) / 2), (u, v) the cell's offset
    from hill k's centre in the hill's axes; hills[k] = (cx, cy, top, sigma, sigma_long, cos, sin)."""
    reach = np.sqrt(-2.0 * HILL_CUTOFF)
    cell_x, cell_y = xs[1] - xs[0], ys[1] - ys[0]
    for k in range(hills.shape[0]):
        cx, cy, top, sigma, sigma_long, cos, sin = hills[k]
        # the bounding box of the ellipse where the exponent exceeds HILL_CUTOFF, in cells
        half_x = reach * np.sqrt((sigma_long * cos) ** 2 + (sigma * sin) ** 2)
        half_y = reach * np.sqrt((sigma_long * sin) ** 2 + (sigma * cos) ** 2)
        j0 = max(0, int(np.floor((cx - half_x - xs[0]) / cell_x)))
        j1 = min(xs.shape[0], int(np.ceil((cx + half_x - xs[0]) / cell_x)) + 1)
        i0 = max(0, int(np.floor((cy - half_y - ys[0]) / cell_y)))
        i1 = min(ys.shape[0], int(np.ceil((cy + half_y - ys[0]) / cell_y)) + 1)
        for i in range(i0, i1):
            dy = ys[i] - cy
            for j in range(j0, j1):
                dx = xs[j] - cx
                u = dx * cos + dy * sin
                v = -dx * sin + dy * cos
                exponent = -0.5 * ((u / sigma_long) ** 2 + (v / sigma) ** 2)
                if exponent > HILL_CUTOFF:
                    h[i, j] += top * np.exp(exponent)


def _finish(spec: GridSpec, h: np.ndarray) -> np.ndarray:
    """Shift the minimum to 0 and clip to the representable range [0, height_scale].

    Raises ValueError if the map holds a NaN or infinity (never for a validated spec: a safety net so that
    no non-finite height reaches MuJoCo's heightfield)."""
    if not np.isfinite(h).all():
        raise ValueError(f"terrain generator {spec.kind!r} produced non-finite heights for {spec!r}")
    h = h - h.min()
    return np.minimum(h, spec.height_scale).astype(np.float32)


def rock(spec: GridSpec, p: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """Rock-and-boulder field on an uneven base with the source tasks' ridge across the route (the stand-in for
    the paper's real-world testbed): the sources' decision, climb or go around, among obstacles they never saw.

    Parameters (metres unless noted): base_std, base_wavelength_min/max (rolling base), rough_std and
    rough_correlation (small-scale unevenness), the ridge_* ones of `stamp_ridge` (RIDGE_DEFAULTS),
    rocks_per_100m2 (count density, dimensionless) with rock_radius_min/max and rock_height_min/max, and
    boulders_per_100m2 with boulder_radius_min/max and boulder_height_min/max (large enough to force detours
    or cause high roll and pitch).
    """
    h = undulation(spec, rng, p["base_std"], p["base_wavelength_min"], p["base_wavelength_max"])
    h += smooth_noise(spec, rng, p["rough_std"], p["rough_correlation"])
    stamp_ridge(spec, rng, h, p)
    area = spec.size_x * spec.size_y / 100.0
    x0, y0, xg, yg = RIDGE_ROUTE
    clear = ((x0, y0, ROUTE_CLEARANCE), (xg, yg, ROUTE_CLEARANCE))  # the car starts and stops on the base
    for size in ("boulder", "rock"):  # boulders first
        radius = (p[f"{size}_radius_min"], p[f"{size}_radius_max"])
        height = (p[f"{size}_height_min"], p[f"{size}_height_max"])
        stamp_rocks(spec, rng, h, round(p[f"{size}s_per_100m2"] * area), radius, height, clear)
    return _finish(spec, h)


def grass(spec: GridSpec, p: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """Undulating topography with gentle small-scale bumps.

    Parameters (metres): hill_std, hill_wavelength_min/max (rolling hills), bump_std, bump_correlation.
    """
    h = undulation(spec, rng, p["hill_std"], p["hill_wavelength_min"], p["hill_wavelength_max"])
    h += smooth_noise(spec, rng, p["bump_std"], p["bump_correlation"])
    return _finish(spec, h)


def concrete(spec: GridSpec, p: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """Undulating topography with smooth surfaces and a few ramps and slabs.

    Parameters: hill_std, hill_wavelength_min/max (metres), slabs_per_100m2 (dimensionless density),
    slab_height_min/max and slab_ramp (horizontal ramp length), in metres.
    """
    h = undulation(spec, rng, p["hill_std"], p["hill_wavelength_min"], p["hill_wavelength_max"])
    count = round(p["slabs_per_100m2"] * spec.size_x * spec.size_y / 100.0)
    stamp_slabs(spec, rng, h, count, (p["slab_height_min"], p["slab_height_max"]), p["slab_ramp"])
    return _finish(spec, h)


def hills(spec: GridSpec, p: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """Undulating ground with steep smooth hills and ridges (see `stamp_hills`): the second round's source
    terrain, where friction decided which flanks the car climbs but going around a hill did not pay.

    Parameters (metres unless noted): base_std, base_wavelength_min/max (the rolling ground), bump_std,
    bump_correlation (small-scale unevenness), hills_per_100m2 (dimensionless density), hill_height_min/max,
    hill_slope_min/max (degrees, the steepest flank), hill_elongation_min/max (dimensionless).
    """
    h = rolling_ground(spec, rng, p)
    count = round(p["hills_per_100m2"] * spec.size_x * spec.size_y / 100.0)
    stamp_hills(
        spec, rng, h, count,
        (p["hill_height_min"], p["hill_height_max"]),
        (p["hill_slope_min"], p["hill_slope_max"]),
        (p["hill_elongation_min"], p["hill_elongation_max"]),
    )  # fmt: skip
    return _finish(spec, h)


def stamp_ridge(spec: GridSpec, rng: np.random.Generator, h: np.ndarray, p: dict[str, float]) -> None:
    """Add to `h` in place one long ridge whose crest crosses the x axis at the origin.

    The crest is a straight segment of length uniform in ridge_length_min/max (metres), turned from the y axis
    by up to +-ridge_angle_max degrees; the x axis crosses it at a point uniform within +-ridge_offset_max of
    its length from its middle. Across the crest the profile is a Gaussian of height uniform in
    ridge_height_min/max (metres) whose steepest flank has a slope uniform in ridge_slope_min/max (degrees);
    beyond the crest's ends it falls off with the same Gaussian, so the ends are as steep as the flanks and
    the ground around them is what lies under the ridge.
    """
    top = rng.uniform(p["ridge_height_min"], p["ridge_height_max"])
    # a Gaussian of height `top` and width sigma has its steepest slope, top / sigma * exp(-1/2), at sigma
    sigma = top * np.exp(-0.5) / np.tan(np.radians(rng.uniform(p["ridge_slope_min"], p["ridge_slope_max"])))
    half = rng.uniform(p["ridge_length_min"], p["ridge_length_max"]) / 2
    angle = np.radians(rng.uniform(-p["ridge_angle_max"], p["ridge_angle_max"]))
    along = np.array([-np.sin(angle), np.cos(angle)])  # the crest's direction (the y axis at angle 0)
    crossing = rng.uniform(-p["ridge_offset_max"], p["ridge_offset_max"]) * 2 * half
    centre = -crossing * along  # so that the x axis meets the crest at along-crest coordinate `crossing`
    xx, yy = _grid(spec)
    u = (xx - centre[0]) * along[0] + (yy - centre[1]) * along[1]
    v = (xx - centre[0]) * along[1] - (yy - centre[1]) * along[0]
    beyond = np.maximum(np.abs(u) - half, 0.0)
    h += top * np.exp(-0.5 * (v**2 + beyond**2) / sigma**2)


def rolling_ground(spec: GridSpec, rng: np.random.Generator, p: dict[str, float]) -> np.ndarray:
    """The `hills` and `ridge` kinds' ground: waves of base_std over base_wavelength_min/max plus bumps of
    bump_std and bump_correlation (metres; ROLLING_GROUND_DEFAULTS)."""
    h = undulation(spec, rng, p["base_std"], p["base_wavelength_min"], p["base_wavelength_max"])
    h += smooth_noise(spec, rng, p["bump_std"], p["bump_correlation"])
    return h


def ridge(spec: GridSpec, p: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """One long ridge (`stamp_ridge`) across the route from (-6, 0) to (6, 0) (`RIDGE_ROUTE`) on the `hills`
    kind's rolling ground: the source tasks' layout, where friction decides between climbing over the crest
    and driving around one of its ends.

    Parameters: the ridge_* ones of `stamp_ridge` (RIDGE_DEFAULTS), and base_std, base_wavelength_min/max,
    bump_std, bump_correlation (metres; the rolling ground, as in `hills`).
    """
    h = rolling_ground(spec, rng, p)
    stamp_ridge(spec, rng, h, p)
    return _finish(spec, h)


RIDGE_ROUTE = (-6.0, 0.0, 6.0, 0.0)
"""The `ridge` kind's start and goal (x, y, x, y), metres: 12 m apart, both clear of the ridge's feet (the
widest ridge, 1.2 m at 26 degrees, reaches about 2.5 sigma = 3.7 m from its crest) and 3.7 m inside the
20 m map's off-map margin."""

ROUTE_CLEARANCE = 0.5
"""No rock or boulder of the `rock` kind reaches within this many metres of the route's start or goal (the
car is 0.48 m long): an episode never starts on a boulder."""

RIDGE_DEFAULTS = {
    "ridge_height_min": 0.9,
    "ridge_height_max": 1.2,
    "ridge_slope_min": 26.0,
    "ridge_slope_max": 30.0,
    "ridge_length_min": 6.0,
    "ridge_length_max": 10.0,
    "ridge_angle_max": 20.0,
    "ridge_offset_max": 0.25,
}
"""The ridge of the `ridge` kind and of the `rock` field. Flanks of 26-30 degrees: above what friction 0.4
holds (tan 21.8 deg = 0.4), below the car's 36-degree sideways tip slope, so that at 0.9 a climb is safe even
when not square to the crest. Crests 0.9-1.2 m high, where the 0.2 m that 2 m/s of speed lifts the car cannot
carry it over. Crests 6-10 m long, up to 20 degrees off square to the route: driving around an end is a real
detour (docs/results/offroad.md)."""
_RIDGE_CHECKS = ParamChecks(
    positive=("ridge_height_min", "ridge_slope_min", "ridge_length_min"),
    non_negative=("ridge_angle_max", "ridge_offset_max"),
    ordered=(
        ("ridge_height_min", "ridge_height_max"),
        ("ridge_slope_min", "ridge_slope_max"),
        ("ridge_length_min", "ridge_length_max"),
    ),
    below=(("ridge_slope_max", 80.0), ("ridge_angle_max", 90.0), ("ridge_offset_max", 0.5)),
)

ROLLING_GROUND_DEFAULTS = {
    "base_std": 0.05,
    "base_wavelength_min": 3.0,
    "base_wavelength_max": 9.0,
    "bump_std": 0.01,
    "bump_correlation": 0.12,
}
"""The rolling ground under the `hills` and `ridge` kinds (`rolling_ground`), metres."""
ROLLING_GROUND_NON_NEGATIVE = ("base_std", "bump_std", "bump_correlation")

HILL_DEFAULTS = {
    "hills_per_100m2": 8.0,
    "hill_height_min": 0.4,
    "hill_height_max": 0.9,
    "hill_slope_min": 22.0,
    "hill_slope_max": 42.0,
    "hill_elongation_min": 1.0,
    "hill_elongation_max": 4.0,
}
"""The hills of the `hills` kind: flanks of 22-42 degrees, none of which friction 0.4
holds (tan 21.8 deg = 0.4), about half of which 0.65 holds (up to 33 degrees) and nearly all of which 0.9 holds
(42 degrees); ridges up to 4:1 make a bypass a real detour."""
_HILL_CHECKS = ParamChecks(
    positive=("hill_height_min", "hill_slope_min", "hill_elongation_min"),
    non_negative=("hills_per_100m2",),
    ordered=(
        ("hill_height_min", "hill_height_max"),
        ("hill_slope_min", "hill_slope_max"),
        ("hill_elongation_min", "hill_elongation_max"),
    ),
    below=(("hill_slope_max", 80.0),),
)


GENERATORS: dict[str, Generator] = {
    "rock": Generator(
        rock,
        {
            "base_std": 0.08,
            "base_wavelength_min": 3.0,
            "base_wavelength_max": 9.0,
            "rough_std": 0.01,
            "rough_correlation": 0.1,
            # rocks and boulders low enough that the tall car can cross the field at all: on higher ones
            # (boulders 0.15-0.4 m, rocks up to 0.08 m, 6 and 80 per 100 m^2) trained sources measured a
            # success rate of 0.25 and 0.10 (docs/results/offroad.md)
            "rocks_per_100m2": 60.0,
            "rock_radius_min": 0.06,
            "rock_radius_max": 0.2,
            "rock_height_min": 0.02,
            "rock_height_max": 0.05,
            "boulders_per_100m2": 4.5,
            "boulder_radius_min": 0.3,
            "boulder_radius_max": 0.7,
            "boulder_height_min": 0.09,
            "boulder_height_max": 0.22,
            **RIDGE_DEFAULTS,
        },
        positive=("base_wavelength_min", "rock_radius_min", "boulder_radius_min", *_RIDGE_CHECKS.positive),
        non_negative=(
            *_RIDGE_CHECKS.non_negative,
            "base_std",
            "rough_std",
            "rough_correlation",
            "rocks_per_100m2",
            "rock_height_min",
            "boulders_per_100m2",
            "boulder_height_min",
        ),
        ordered=(
            ("base_wavelength_min", "base_wavelength_max"),
            ("rock_radius_min", "rock_radius_max"),
            ("rock_height_min", "rock_height_max"),
            ("boulder_radius_min", "boulder_radius_max"),
            ("boulder_height_min", "boulder_height_max"),
            *_RIDGE_CHECKS.ordered,
        ),
        below=_RIDGE_CHECKS.below,
        route=RIDGE_ROUTE,
    ),
    "hills": Generator(
        hills,
        {**ROLLING_GROUND_DEFAULTS, **HILL_DEFAULTS},
        positive=("base_wavelength_min", *_HILL_CHECKS.positive),
        non_negative=(*ROLLING_GROUND_NON_NEGATIVE, *_HILL_CHECKS.non_negative),
        ordered=(("base_wavelength_min", "base_wavelength_max"), *_HILL_CHECKS.ordered),
        below=_HILL_CHECKS.below,
    ),
    "ridge": Generator(
        ridge,
        {**ROLLING_GROUND_DEFAULTS, **RIDGE_DEFAULTS},
        positive=("base_wavelength_min", *_RIDGE_CHECKS.positive),
        non_negative=(*ROLLING_GROUND_NON_NEGATIVE, *_RIDGE_CHECKS.non_negative),
        ordered=(("base_wavelength_min", "base_wavelength_max"), *_RIDGE_CHECKS.ordered),
        below=_RIDGE_CHECKS.below,
        route=RIDGE_ROUTE,
    ),
    "grass": Generator(
        grass,
        {
            "hill_std": 0.2,
            "hill_wavelength_min": 3.0,
            "hill_wavelength_max": 10.0,
            "bump_std": 0.012,
            "bump_correlation": 0.12,
        },
        positive=("hill_wavelength_min",),
        non_negative=("hill_std", "bump_std", "bump_correlation"),
        ordered=(("hill_wavelength_min", "hill_wavelength_max"),),
    ),
    "concrete": Generator(
        concrete,
        {
            "hill_std": 0.2,
            "hill_wavelength_min": 3.0,
            "hill_wavelength_max": 10.0,
            "slabs_per_100m2": 1.5,
            "slab_height_min": 0.05,
            "slab_height_max": 0.15,
            "slab_ramp": 0.4,
        },
        positive=("hill_wavelength_min", "slab_ramp"),
        non_negative=("hill_std", "slabs_per_100m2", "slab_height_min"),
        ordered=(("hill_wavelength_min", "hill_wavelength_max"), ("slab_height_min", "slab_height_max")),
    ),
}
"""Registered terrain kinds. Add a kind by writing a generator and registering it here."""


def generate(spec: GridSpec) -> Heightmap:
    """The heightmap of `spec` (float32, metres, shape `spec.shape`, values in [0, spec.height_scale])."""
    return GENERATORS[spec.kind].fn(spec, spec.resolved_params(), _rng(spec))
