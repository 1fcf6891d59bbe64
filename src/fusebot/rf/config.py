"""How the tag localizer is tuned (:class:`LocalizerConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.rf.phase_model import Table
from fusebot.validation import InputError, check_ranges, ranged


@dataclass(frozen=True)
class LocalizerConfig:
    """Tuning of :func:`~fusebot.rf.localize.localize_tag`.

    Attributes:
        coarse_step_m: hologram grid spacing (keep below a quarter wavelength, ~8 cm at UHF).
        coarse_max_reads: reads used for the hologram and the free-space fits that seed
            the final ones (evenly subsampled), for speed.
        n_peaks: hologram peaks refined.
        soft_l1_scale: residual scale where the robust loss turns linear (chordal units).
        table_z_m: height of the flat table the tags lie on; the refinement then fits a
            two-ray channel (line of sight plus the table's image) and estimates the
            table's reflection. None: free space.
        table_permittivity: with a range (low, high), the table reflects as a dielectric
            (Fresnel's coefficient for the wave polarized along it, at each read's angle of
            incidence) whose permittivity is estimated within the range (2-5: wood,
            laminate, particle board). None: one reflection coefficient for every angle,
            estimated within ``table_reflection`` +- ``table_reflection_tolerance``.
            Either way it is bounded: left free, the tag's height and the reflection trade
            off and the fit is flat over several cm of height; multipath residuals are too
            correlated for a soft prior to break the tie.
        lower_restarts_m: the best free-space fit also seeds two-ray fits this much lower.
            Near the table the line of sight and its image nearly coincide, and a fit
            started from above settles in a twin minimum several cm too high.
        tolerance: the fits stop when the cost, the position (relative to its norm: 1e-4
            is 0.03 mm here) or the gradient change by less than this.
        phase_period_rad: the reported phase is modulo this: 2 pi, or pi for readers with
            the pi ambiguity (the fits then compare doubled phases, exp(2 j theta), whose
            offsets per channel are as unknown as the phases' own).
        excess_scale_std, excess_tilt_std_m: how wrong the overburden's excess paths are
            for one tag, carried into the covariance (not fitted): a factor
            ``1 + N(0, excess_scale_std^2)`` on all of them, plus ``N(0, excess_tilt_std_m^2)``
            times each path's unit direction along x and along y (the tag's own item on one
            side of it). Measured against the world's true excess on the seed-1 piles by
            ``benchmarks/excess_oracle.py``, the search's scan: 0.75 and 0.38 cm RMS.
        model_error_std_m: (horizontal, vertical) standard deviation of what the channel
            model misses (multipath off items and the arm, the tag's pattern, the arm's
            pose error), added to the covariance of every estimate; estimated by
            ``benchmarks/calibrate_rf_uncertainty.py`` on development piles as the error
            the rest of the covariance does not explain (seed 1, pile sets 100-107, 70
            tags: 0.74 and 0.81 cm).
        line_phase_error_rad: the phase error the channel model leaves in a straight-line
            scan's phase profile, at the ends of the aperture, as a curvature (multipath,
            the antenna's and the tag's patterns). The distance from the line comes from
            that curvature alone (phase ~ r + s^2 / 2r along the line), so it moves the
            distance by ``2 lambda e r^2 / (pi L^2)`` (distance r, aperture L): added to
            the distance's variance in the line's coordinates. Estimated by
            ``benchmarks/calibrate_line_uncertainty.py`` on development line scans of the
            world (seed 3, pile sets 100-102, five line settings, 125 tags: 0.304 rad).
    """

    coarse_step_m: float = ranged(0.04, 0.005, 0.08, unit="m", why="at most a quarter "
                                  "wavelength at UHF")
    coarse_max_reads: int = ranged(256, 8, 100_000)
    n_peaks: int = ranged(3, 1, 100)
    soft_l1_scale: float = ranged(0.3, 0.0, 10.0, low_open=True)
    table_z_m: float | None = ranged(0.0, -1.0, 1.0, unit="m")
    table_permittivity: tuple[float, float] | None = ranged((2.0, 5.0), 1.0, 100.0,
                                                            low_open=True)
    table_reflection: float = ranged(-0.3, -1.0, 1.0, why="an amplitude coefficient")
    table_reflection_tolerance: float = ranged(0.1, 0.0, 1.0)
    lower_restarts_m: tuple[float, ...] = ranged((0.04, 0.08), 0.0, 0.5, unit="m")
    tolerance: float = ranged(1e-4, 0.0, 0.1, low_open=True)
    excess_scale_std: float = ranged(0.75, 0.0, 10.0)
    excess_tilt_std_m: float = ranged(0.004, 0.0, 0.1, unit="m")
    model_error_std_m: tuple[float, float] = ranged((0.0074, 0.0081), 0.0, 0.1, unit="m")
    line_phase_error_rad: float = ranged(0.30, 0.0, np.pi, unit="rad")
    phase_period_rad: float = 2 * np.pi

    def __post_init__(self) -> None:
        check_ranges(self)
        if not any(np.isclose(self.phase_period_rad, p) for p in (np.pi, 2 * np.pi)):
            raise InputError(f"phase_period_rad: pi or 2 pi, got {self.phase_period_rad}")
        eps = self.table_permittivity
        if eps is not None and not (len(eps) == 2 and eps[0] < eps[1]):
            raise InputError(f"table_permittivity: need (low, high), low < high, got {eps}")
        if len(self.model_error_std_m) != 2:
            raise InputError("model_error_std_m: need (horizontal, vertical), got "
                             f"{self.model_error_std_m}")

    @property
    def harmonic(self) -> int:
        """1 for phases over 2 pi, 2 for phases modulo pi (the fits use exp(j h theta))."""
        return int(round(2 * np.pi / self.phase_period_rad))

    def table(self) -> Table | None:
        """The table model the final fits use (None: free space)."""
        if self.table_z_m is None:
            return None
        return Table(self.table_z_m, self.table_permittivity is not None)

    def table_bounds(self) -> tuple[float, float, float]:
        """(start, lower, upper) of the table's fitted parameter: its permittivity (a
        Fresnel table) or its reflection coefficient."""
        if self.table_permittivity is not None:
            low, high = self.table_permittivity
            return float(np.sqrt(low * high)), low, high
        g0, dg = self.table_reflection, self.table_reflection_tolerance
        return g0, g0 - dg, g0 + dg
