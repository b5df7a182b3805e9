"""What cleaning a recording touched, and why: :class:`CleaningReport`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CleaningReport"]


@dataclass(frozen=True)
class CleaningReport:
    """How many samples the loader touched, and why.

    Counts are samples (rows), except ``gaps`` and ``steps`` which count splits.
    """

    n_rows: int = 0
    nan: int = 0
    duplicate_time: int = 0
    time_reversal: int = 0
    sign_flip: int = 0
    spike: int = 0
    too_short: int = 0
    stationary: int = 0
    gaps: int = 0
    steps: int = 0
    n_kept: int = 0
    n_trajectories: int = 0
    time_unit: str = "s"
    dt: float = float("nan")
    window: int = 0
    polyorder: int = 0
    position_noise: float = float("nan")
    velocity_noise: float = float("nan")
    speed_threshold: float = float("nan")
    difference_noise: float = float("nan")

    @property
    def dropped(self) -> int:
        """Samples removed (NaN, time faults, spikes, too-short pieces, stationary)."""
        return (
            self.nan
            + self.duplicate_time
            + self.time_reversal
            + self.spike
            + self.too_short
            + self.stationary
        )

    @property
    def touched(self) -> int:
        """Samples dropped or repaired."""
        return self.dropped + self.sign_flip

    def lines(self) -> list[str]:
        """The report as short human-readable lines."""
        reasons = [
            ("missing or NaN value", self.nan, "dropped"),
            ("duplicate timestamp", self.duplicate_time, "dropped"),
            ("timestamp going back", self.time_reversal, "dropped"),
            ("sign flip (tracker hemisphere)", self.sign_flip, "repaired: negated back"),
            ("isolated jump (spike)", self.spike, "dropped"),
            ("piece too short to differentiate", self.too_short, "dropped"),
            ("stationary (speed below threshold)", self.stationary, "dropped"),
        ]
        out = [
            f"read {self.n_rows} rows; kept {self.n_kept} moving samples in "
            f"{self.n_trajectories} trajectory(ies); touched {self.touched} "
            f"({self.dropped} dropped, {self.sign_flip} repaired)"
        ]
        out += [f"  {n:>7}  {reason}: {what}" for reason, n, what in reasons if n]
        if self.gaps or self.steps:
            out.append(
                f"  splits: {self.gaps} at time gaps, {self.steps} at unexplained jumps (steps)"
            )
        out.append(
            f"  time unit {self.time_unit}; dt {self.dt:.4g} s; Savitzky-Golay window "
            f"{self.window} samples, polyorder {self.polyorder}"
        )
        out.append(
            f"  noise: position {self.position_noise:.3g}, velocity {self.velocity_noise:.3g} "
            f"(white-noise model) per coordinate; stationary below speed "
            f"{self.speed_threshold:.3g}; raw differences minus smoothed velocity: rms "
            f"{self.difference_noise:.3g} per coordinate"
        )
        return out
