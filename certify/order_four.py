"""The r = 4 loop the main job proves live (docs/theory.md §6.11): Hong's controller with ``l = (1, 1, 4, 80)``,
``kP = kI = 1`` and its synthesised ``V1``, pinned in ``certify/pinned/``.

The pinned ``V1`` is what the synthesis with its default options returns for these gains; pinning it keeps the proof
the same whatever a later synthesis returns. It is not trusted: it is validated on reading (homogeneous, C^1) and
every hypothesis is proved for it here. The constants are refined to a gap of :data:`GAP`, within :data:`BOXES` boxes
each: H1's ``c`` stays far from its best point at any budget this job can afford (it crosses 0 after some 15 M
boxes), and a box budget keeps the proof the same on a loaded machine as on a quiet one.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from certify.api import certify_tuning
from certify.core.results import CheckResult
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.synthesis.cutting_planes import Synthesis, given_status
from controllers import make_controller
from controllers.plants import PlantBounds
from controllers.synthesised import Synthesised

__all__ = ["ORDER_FOUR", "PINNED", "GAP", "BOXES", "pinned_v1", "order_four_check"]

ORDER_FOUR = (4, "hong", (1.0, 1.0, 4.0, 80.0))
PINNED = Path(__file__).resolve().parent / "pinned" / "r4-hong-1-1-4-80.json"
GAP = 0.5
BOXES = 20_000_000


def pinned_v1(path: Path = PINNED) -> Synthesis:
    """The synthesised ``V1`` pinned in ``path`` (every term validated on reading: homogeneous of Hong's degree,
    C^1), as a found synthesis (:func:`~certify.synthesis.cutting_planes.given_status`): it is proved, not
    synthesised again."""
    data = json.loads(Path(path).read_text())
    r, name, gains = data["input"]["order"], data["input"]["controller"], data["input"]["gains"]
    lyapunov = Synthesised.from_spec(make_controller(name, r, list(gains)), data["synthesis"])
    return Synthesis(
        given_status(data["synthesis"]),
        lyapunov,
        eta=None,
        rounds=0,
        constraints=0,
        coefficients=len(lyapunov.basis),
        message=f"V1 pinned in certify/pinned/{Path(path).name} (not synthesised here)",
    )


def order_four_check(
    plant: PlantBounds, check: CheckOptions, rigor: RigorOptions, seconds: float | None = None
) -> CheckResult:
    """H1-H3 and Theorems 1 and 2 (and what follows for ``plant``) of :data:`ORDER_FOUR` with its pinned ``V1``,
    sampled with ``check`` then proved with ``rigor`` at the gap :data:`GAP`, :data:`BOXES` boxes and
    ``seconds`` (``None``: ``rigor``'s) per constant."""
    r, name, gains = ORDER_FOUR
    rigor = replace(rigor, gap=GAP, max_boxes=BOXES, seconds=rigor.seconds if seconds is None else seconds)
    return certify_tuning(
        r,
        name,
        list(gains),
        plant=plant,
        options=check,
        rigor=rigor,
        lyapunov="synthesised",
        synthesis=pinned_v1(),
    )
