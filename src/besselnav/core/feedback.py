"""The feedback re-fit: closing Bessel's controller's loop on a measured position.

The paper's law (eq. 3) is open loop in position: ``C`` is fitted once at the start (and
re-solved at a switch, eq. 6) and the position follows from ``X(theta) = G(theta) C`` (eq. 1),
never from a measurement.  With ``feedback = "refit"`` the sampled engine compares each position
reading ``X_m`` with that prediction at the measured heading ``theta_m`` and, when
``|X_m - G(theta_m) C| > tolerance``, fits ``C`` again to the measured pose and goes on
(:meth:`besselnav.core.controller.BesselController.refit`): as at the start before any switch
(unique for ``N = 2``, minimum norm for ``N >= 3``); after a switch keeping the forward speed
too, so that the re-fit keeps the switch's reversal.  Without a disturbance or a sensor error the
prediction holds to the zero-order hold's own error (far below any sensible tolerance at the
paper's rates), so no re-fit happens and the run is the open-loop run.

With ``N = 2`` and a re-fit at every sample this is the time-invariant feedback
``u1 = H(theta) G(theta)^-1 X`` (García 2020): ``C = G(theta)^-1 X`` is the unique fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import _validation as check

#: The values of ``[controller] feedback``.
FEEDBACK_MODES = ("none", "refit")
#: Default ``refit_tolerance``, m.
DEFAULT_REFIT_TOLERANCE = 0.01


@dataclass(frozen=True, slots=True)
class Feedback:
    """How the controller uses a position reading.

    Parameters
    ----------
    mode : str
        ``"none"`` (the paper's open loop, default) or ``"refit"``.
    tolerance : float
        ``refit``: the distance (m, ``> 0``) between reading and prediction that triggers a re-fit.
    """

    mode: str = "none"
    tolerance: float = DEFAULT_REFIT_TOLERANCE

    def __post_init__(self) -> None:
        if self.mode not in FEEDBACK_MODES:
            known = ", ".join(repr(m) for m in FEEDBACK_MODES)
            raise check.ParameterError("feedback", f"must be one of {known}, got {self.mode!r}")
        object.__setattr__(self, "tolerance", check.positive("refit_tolerance", self.tolerance))

    @property
    def refit(self) -> bool:
        """Whether the controller re-fits on position readings (``mode == "refit"``)."""
        return self.mode == "refit"

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[controller]`` table."""
        return {"feedback": self.mode, "refit_tolerance": self.tolerance}
