"""The constants a check reports, in the order both its tables show them (the terminal's, ``certify check``, and
the report's, reports/document.py): one row each, where it sits in a :class:`~certify.core.results.CheckResult`
(and in its JSON), its two labels, written once, and the specification it shows (issue 30, item 1).

A row that is a constant names its :class:`~certify.theorems.specification.Constant` (its sense: the value shown
is a lower bound of a minimum, an upper bound of a maximum); a row that is assembled (``A``, the ``lambda0``,
``delta0``, the reset margin) names none and says what it is assembled from, with the specifications it
``rests_on``. Every specification a check computes is a row's or one a row rests on, but for those of
:data:`NOT_TABULATED`.
"""

from __future__ import annotations

from dataclasses import dataclass

from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.specification import Constant, Sense

__all__ = ["NOT_TABULATED", "Shown", "SHOWN"]


@dataclass(frozen=True)
class Shown:
    """A constant as the tables show it: ``short``, its terminal label; ``label``, the report's; ``path``, the
    path of the record it is a field of (``theorem1``, ``hypotheses.H1``); ``key``, the field (with ``key_sampled``
    and ``key_certified`` beside it where the record has them); ``constant``, the specification whose extremum it
    is, or ``None`` for a row ``assembled`` from the specifications it ``rests_on`` (module docstring)."""

    short: str
    label: str
    path: str
    key: str
    constant: Constant | None = None
    assembled: str = ""
    rests_on: tuple[Constant, ...] = ()

    def record(self, result):
        """The record of ``result`` (a check result, or its JSON as a ``dict``) that holds the constant."""
        for name in self.path.split("."):
            result = result[name] if isinstance(result, dict) else getattr(result, name)
        return result

    @property
    def sense(self) -> Sense | None:
        """The sense of the row's constant (``None`` for an assembled row)."""
        return None if self.constant is None else SPECIFICATIONS[self.constant].sense


SHOWN = (
    # V > 0 is a synthesised V's lemma, proved with H1
    Shown("H1  c", "H1 c", "hypotheses.H1", "c", constant=Constant.C, rests_on=(Constant.POSITIVITY,)),
    Shown("H2  max d_rV1 u0", "H2 max d_rV1 u0", "hypotheses.H2", "max_drV1_u0", constant=Constant.H2),
    Shown("H3  v1", "H3 v1", "hypotheses.H3", "v1", constant=Constant.V1),
    Shown(
        "Th1 A",
        "Theorem 1 A",
        "theorem1",
        "A",
        assembled="chosen: given, or the maximiser of d(A) above A_pos and A_dec, raised past a refuting point or A_c",
        rests_on=(Constant.A_POS, Constant.A_DEC, Constant.A_H1),
    ),
    Shown("Th1 d", "Theorem 1 d", "theorem1", "d", constant=Constant.DECAY),
    Shown("Th2 phi*", "Theorem 2 phi*", "theorem2", "phi_star", constant=Constant.PHI_STAR),
    Shown(
        "Th2 lambda0",
        "Theorem 2 lambda0",
        "theorem2",
        "lambda0",
        assembled="phibar / phi*",
        rests_on=(Constant.PHI_STAR,),
    ),
    Shown(
        "Th3 delta0",
        "Theorem 3 delta0",
        "theorem3",
        "delta0",
        assembled="min slack / gain on the samples; the flow margin m decides rho < delta0",
        rests_on=(Constant.THEOREM3_MARGIN,),
    ),
    Shown(
        "Th3 flow margin m",
        "Theorem 3 flow margin m at rho",
        "theorem3",
        "flow_margin",
        constant=Constant.THEOREM3_MARGIN,
    ),
    Shown(
        "Th3 reset margin",
        "Theorem 3 reset margin m_R",
        "theorem3",
        "reset_margin",
        assembled="d' - c2 (gamma_M / gamma_d) kI v1",
        rests_on=(Constant.C2, Constant.V1),
    ),
    Shown(
        "Th3 lambda0",
        "Theorem 3 lambda0",
        "theorem3",
        "lambda0",
        assembled="1 / (1/lambda0)",
        rests_on=(Constant.THEOREM3_SCALE,),
    ),
    Shown(
        "Prop1 delta0'",
        "Proposition 1 delta0'",
        "prop1",
        "delta0",
        assembled="min slack / gain on the samples; the flow margin m' decides rho < delta0'",
        rests_on=(Constant.PROP1_MARGIN,),
    ),
    Shown(
        "Prop1 flow margin m'",
        "Proposition 1 flow margin m' at rho",
        "prop1",
        "flow_margin",
        constant=Constant.PROP1_MARGIN,
    ),
    Shown(
        "Prop1 lambda0",
        "Proposition 1 lambda0",
        "prop1",
        "lambda0",
        assembled="Phi / Phi*",
        rests_on=(Constant.PROP1_PHI_STAR,),
    ),
)

NOT_TABULATED = {
    Constant.CONTROL: "the control gain K of the decay sweep (decay_sweep.control_gain), sampled, for the control "
    "bounds at each d'; no rigorous proof of it and no row",
}
