"""Result objects of a certificate check, and their JSON form (``format``, changelog below).

A status says how a value was obtained: ``sampled`` (extremum over finitely
many points of the sphere: an optimistic estimate), ``certified`` (proved for
every point, by the rigorous stage), ``refuted`` (a counterexample, confirmed
in high precision), ``uncertified`` (the rigorous stage ran out of budget),
``not_applicable`` (a hypothesis it depends on failed, or an input is missing).

Changelog of ``format``:
  1. first version.
  2. ``input.plant`` under the names of :class:`controllers.plants.PlantBounds` (``gammabar``, ``phibar``,
     ``phi_M``); each rigorous proof is a :class:`Proof` (outcome, certified bound, best point value, gap,
     boxes, open leaves); the guided synthesis records its rounds and cuts.
  3. ``theorem3`` and ``prop1`` gain ``flow_margin`` (``_sampled``, ``_certified``): the rigorous stage proves
     ``rho < delta0`` (``delta0'``) by the flow margin at ``rho``; their ``delta0_certified`` is gone
     (``delta0`` stays the sampled value).
  4. ``claims``: each ``--claim NAME=VALUE`` with its own verdict (:class:`Claim`); the hypothesis or theorem it
     is about is computed as without it, so a refuted claim no longer refutes it. ``rigorous.user_claims`` is
     gone (``rigorous.claims``: the names and values).
  5. ``kind``: ``"check"``, the registry's name of this kind of file (certify/core/formats.py), by which
     ``certify confirm`` tells a check from a tuning.
  6. each hypothesis and theorem has ``statuses``: the status of each value the tables show
     (certify/core/table.py), as its record carries it (:meth:`Values.value_status`).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import json
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .formats import format_of
from .records import RecordError, fields_of, from_plain, header
from .table import SHOWN

FORMAT = format_of("check")

__all__ = [
    "Status",
    "Values",
    "CheckInput",
    "Counterexample",
    "Outcome",
    "Proof",
    "Hypotheses",
    "Theorem1",
    "Theorem2",
    "Theorem3",
    "Prop1",
    "Claim",
    "TheoremSweep",
    "DecaySweep",
    "CheckResult",
    "FORMAT",
    "carries_v",
    "plain",
]


class Status(enum.StrEnum):
    SAMPLED = "sampled"
    CERTIFIED = "certified"
    REFUTED = "refuted"
    UNCERTIFIED = "uncertified"
    NOT_APPLICABLE = "not_applicable"


class Values:
    """A hypothesis or a theorem whose values each carry a status: the group's ``status``, but ``sampled`` for a
    value in ``SAMPLED_ONLY`` in a certified group (the rigorous stage does not certify it: Theorem 3's ``delta0``
    and Proposition 1's ``delta0'``, of which it proves ``rho < delta0`` by the flow margin; docs/theory.md §4,
    §5), and ``certified`` for a value in ``PROVED_APART`` once its own ``<value>_certified`` bound is set, whatever
    the group's (Theorem 3's flow margin, proved while its reset condition (R) fails)."""

    SAMPLED_ONLY: ClassVar[tuple[str, ...]] = ()
    PROVED_APART: ClassVar[tuple[str, ...]] = ()

    def value_status(self, key: str) -> Status:
        """The status of the value ``key`` of this group (module docstring)."""
        if key in self.PROVED_APART and getattr(self, f"{key}_certified") is not None:
            return Status.CERTIFIED
        if self.status == Status.CERTIFIED and key in self.SAMPLED_ONLY:
            return Status.SAMPLED
        return Status(self.status)


@dataclass(frozen=True)
class CheckInput:
    """What a check was asked: the order-``order`` ``controller`` with gains ``l`` (``gains``), the host gains ``kP``,
    ``kI``, the plant's bounds (under :class:`controllers.plants.PlantBounds`'s names), the samples and seed of the
    sampled stage, ``d' = decay_fraction d``, the reset period, the family of ``V1`` (``hong``, ``synthesised``), the
    initial state of the settling-time bounds, and an ``A`` (``--A``) or ``A_above`` (``--A-above``) the user chose
    (``None``: not chosen; left out of the JSON then)."""

    order: int
    controller: str
    gains: tuple[float, ...]
    kP: float
    kI: float
    plant: dict
    samples: int
    seed: int
    decay_fraction: float
    reset_period: float
    lyapunov: str = "hong"
    initial_state: tuple[float, ...] | None = None
    A: float | None = None
    A_above: float | None = None

    def __post_init__(self):  # plain numbers and tuples, whatever sequences the caller gave
        object.__setattr__(self, "gains", tuple(float(g) for g in self.gains))
        if self.initial_state is not None:
            object.__setattr__(self, "initial_state", tuple(float(z) for z in self.initial_state))

    def to_dict(self) -> dict:
        """The JSON form: every field, ``A`` and ``A_above`` only when chosen."""
        out = plain(dataclasses.asdict(self))
        return {k: v for k, v in out.items() if k not in ("A", "A_above") or v is not None}


@dataclass(frozen=True)
class Counterexample:
    """A point where a claimed inequality fails, with the value there in float and in 50-digit arithmetic."""

    point: tuple[float, ...]
    value: float
    value_high_precision: str
    claim: str

    def __post_init__(self):  # plain floats, whatever numpy scalars the point was built from
        object.__setattr__(self, "point", tuple(float(c) for c in self.point))
        object.__setattr__(self, "value", float(self.value))


class Outcome(enum.StrEnum):
    """How a minimisation ended: the gap (or the sign claim) was reached, the budget ran out first, leaves that
    cannot be halved any more (no float inside a side) kept it from being reached, or a point refuted the sign."""

    CONVERGED = "converged"
    BUDGET = "budget"
    STUCK = "stuck"
    REFUTED = "refuted"


@dataclass(frozen=True)
class Proof:
    """The rigorous stage's record of one certified extremum (:func:`certify.rigorous.optimise.minimise`).

    ``statement``: what was proved (or tried) on the whole sphere; ``outcome``: ``converged`` (the gap was
    reached), ``budget`` (the budget ran out first: ``bound`` is still certified), ``stuck`` (leaves that cannot be
    halved any more kept the gap from being reached: ``bound`` is still certified) or ``refuted`` (a point
    violates the statement: ``point``, ``chart``, ``value``); ``bound``: the certified bound of the constant
    (a lower bound for a minimum, an upper bound for a maximum; ``None`` when none is finite); ``best``: the
    best value attained at a point (the other side); ``gap = |best - bound| / |best|``; ``worst``, for a proof
    that did not converge, where its bound comes from: the chart, the box (chart parameters ``lo``, ``hi``), its
    enclosure's bound, and the point of that box with the worst value found (chart parameters and the point of the
    sphere) with that value in 50 digits (a string), all in the constant's own sense.
    """

    constant: str
    statement: str
    outcome: Outcome
    bound: float | None
    best: float | None
    gap: float | None
    boxes: int
    seconds: float
    point: tuple | None = None
    chart: str | None = None
    open_leaves: int = 0
    worst: dict | None = None

    def __post_init__(self):
        object.__setattr__(self, "outcome", Outcome(self.outcome))  # also from a string read back from JSON


@dataclass(frozen=True)
class H1(Values):
    status: Status
    c: float | None
    argmin: tuple[float, ...] | None
    counterexample: Counterexample | None = None
    history: tuple[tuple[int, float], ...] = ()
    c_sampled: float | None = None
    c_certified: float | None = None
    proofs: tuple[Proof, ...] = ()
    reason: str = ""

    @property
    def value(self):
        return None if self.counterexample is None else self.counterexample.value


@dataclass(frozen=True)
class H2(Values):
    status: Status
    max_drV1_u0: float
    argmax: tuple[float, ...]
    counterexample: Counterexample | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class H3(Values):
    status: Status
    v1: float
    argmax: tuple[float, ...]
    history: tuple[tuple[int, float], ...] = ()
    v1_sampled: float | None = None
    v1_certified: float | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class Hypotheses:
    H1: H1
    H2: H2
    H3: H3
    samples: int

    def needed(self, kP: float) -> tuple:
        """The hypotheses Theorem 1's proof uses at this ``kP``: H1, H3, and H2 only when ``kP > 1``, since H2
        enters ``a = (3/2) V^{1/2} (V1dot + (kP - 1) d_r V1 u0)`` through ``(kP - 1)`` alone (docs/theory.md §2)."""
        return (self.H1, self.H2, self.H3) if kP > 1 else (self.H1, self.H3)

    def hold_for(self, kP: float) -> bool:
        """No hypothesis Theorem 1 uses at this ``kP`` is refuted or not applicable."""
        return all(h.status not in (Status.REFUTED, Status.NOT_APPLICABLE) for h in self.needed(kP))


@dataclass(frozen=True)
class Theorem1(Values):
    status: Status
    A_pos: float | None = None
    A_dec: float | None = None
    A: float | None = None
    d: float | None = None
    argmin: tuple[float, ...] | None = None
    samples: int = 0
    history: tuple[tuple[int, float], ...] = ()
    reason: str = ""
    d_sampled: float | None = None
    d_certified: float | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class Theorem2(Values):
    status: Status
    decay: float | None = None
    phi_star: float | None = None
    phi_star_paper: float | None = None
    c2: float | None = None
    lambda0: float | None = None
    settling_time_bound: float | None = None
    settling_time_lambda: float | None = None
    argmin: tuple[float, ...] | None = None
    reason: str = ""
    phi_star_sampled: float | None = None
    phi_star_certified: float | None = None
    lambda0_sampled: float | None = None
    lambda0_certified: float | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class Theorem3(Values):
    """Theorem 3 at ``d' = decay`` (docs/theory.md §4). ``delta0`` (and ``delta_gamma``) is sampled, also after
    the rigorous stage, which proves ``rho < delta0`` as ``flow_margin > 0`` instead: ``flow_margin`` is
    ``min (-Wdot - d' W^{2/3} - rho (kP |d_r W u0| + kI |d_xi W d_r V1|)) / W^{2/3}`` over the sphere at the
    plant's ``rho`` (``flow_margin_certified``: its certified lower bound, set once it is proved positive)."""

    SAMPLED_ONLY: ClassVar[tuple[str, ...]] = ("delta0",)
    PROVED_APART: ClassVar[tuple[str, ...]] = ("flow_margin",)

    status: Status
    decay: float | None = None
    delta0: float | None = None
    delta_gamma: float | None = None
    phi_star: float | None = None
    gamma_tilde: float | None = None
    box_rho: float | None = None
    reset_margin: float | None = None
    reset_margin_paper: float | None = None
    lambda0: float | None = None
    lambda0_paper: float | None = None
    reset_period: float = 1.0
    lp_constraints: int = 0
    convergence: str = ""
    reason: str = ""
    delta0_sampled: float | None = None
    lambda0_sampled: float | None = None
    lambda0_certified: float | None = None
    flow_margin: float | None = None
    flow_margin_sampled: float | None = None
    flow_margin_certified: float | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class Prop1(Values):
    """Proposition 1 at ``d' = decay`` (docs/theory.md §5). ``delta0`` (``delta0'``) is sampled, also after the
    rigorous stage, which proves ``rho < delta0'`` as ``flow_margin > 0`` instead: ``flow_margin`` is
    ``min (-Wdot - d' W^{2/3} - rho |d_r W (kP u0 + xi)|) / W^{2/3}`` over the sphere at the plant's ``rho``
    (``flow_margin_certified``: its certified lower bound, set once it is proved positive)."""

    SAMPLED_ONLY: ClassVar[tuple[str, ...]] = ("delta0",)
    PROVED_APART: ClassVar[tuple[str, ...]] = ("flow_margin",)

    status: Status
    decay: float | None = None
    delta0: float | None = None
    Phi_star: float | None = None
    lambda0: float | None = None
    reason: str = ""
    delta0_sampled: float | None = None
    lambda0_sampled: float | None = None
    lambda0_certified: float | None = None
    flow_margin: float | None = None
    flow_margin_sampled: float | None = None
    flow_margin_certified: float | None = None
    proofs: tuple[Proof, ...] = ()


@dataclass(frozen=True)
class Claim:
    """A user's claim ``NAME=VALUE`` (``--claim``) and its own verdict, apart from that of the hypothesis or theorem
    it is about (which is computed as without it): ``certified`` (the certified bound reaches it), ``refuted`` (a
    point where it fails, by interval arithmetic at that point: ``point``, ``value`` there), ``uncertified`` or
    ``not_applicable`` (what it is about does not hold or was not reached: ``reason``). ``bound``: the certified
    bound it was decided against; ``proof``: its own proof, when the constant's did not decide it."""

    name: str
    value: float
    status: Status
    statement: str
    bound: float | None = None
    point: tuple | None = None
    point_value: float | None = None
    reason: str = ""
    proof: Proof | None = None


@dataclass(frozen=True)
class TheoremSweep:
    """One theorem over the grid of decay fractions: where it holds on the samples, and its numbers there.

    ``holds_for``: the open interval ``(f_lo, f_hi)`` of fractions ``d'/d`` where it holds on the samples
    (``None``: none); ``delta0[i]``: its ``delta0`` (or ``delta0'``) at ``fractions[i]`` (``None`` for
    Theorem 2); ``lambda0[i]``, ``settling_time_bound[i]``, ``control_bound[i]``: at the plant's ``lambda0``
    where it holds (``None`` elsewhere; the last two need an initial state); ``best_fraction``: the grid
    fraction with the smallest ``lambda0``.
    """

    theorem: str
    holds_for: tuple | None
    delta0: tuple
    lambda0: tuple
    settling_time_bound: tuple
    control_bound: tuple
    best_fraction: float | None
    reason: str = ""


@dataclass(frozen=True)
class DecaySweep:
    """Theorems 2, 3 and Proposition 1 for every ``d' = f d`` on the grid ``fractions`` (sampled)."""

    fractions: tuple
    d: float
    reset_from: float  # f_R: (R) holds iff d' > f_R d
    flow_to: float  # f_F: Theorem 3's flow condition (F) admits the plant's rho iff d' < f_F d
    reset_ratio: tuple  # m_R / d' at each fraction
    control_gain: float  # K = max (kP |u0| + |xi|) / W^{1/3} on the samples
    theorem2: TheoremSweep
    theorem3: TheoremSweep
    prop1: TheoremSweep

    def theorem(self, name: str) -> TheoremSweep:
        """The sweep of ``theorem2``, ``theorem3`` or ``prop1``."""
        return {"theorem2": self.theorem2, "theorem3": self.theorem3, "prop1": self.prop1}[name]


@dataclass(frozen=True)
class CheckResult:
    """Everything a check found for one tuning (the library call's return value)."""

    input: CheckInput
    hypotheses: Hypotheses
    theorem1: Theorem1
    theorem2: Theorem2
    theorem3: Theorem3
    prop1: Prop1
    timings: dict = field(default_factory=dict)
    rigorous: dict | None = None  # how the rigorous stage ran (margin, budget, switching treatment), or None
    synthesis: dict | None = None  # the synthesised Lyapunov function (basis, theta, LP record), or None
    decay_sweep: DecaySweep | None = None  # Theorems 2, 3 and Proposition 1 over d' = f d (sampled), or None
    claims: tuple[Claim, ...] = ()  # each --claim with its own verdict (rigorous runs only)
    certificate: dict | None = field(default=None, repr=False)  # re-checkable proof data; its own file, not JSON

    @property
    def holds(self) -> bool:
        """The exit-code verdict: every requested claim holds. A check requests H1-H3 and Theorem 1, certified
        (rigorous run) or holding on the samples (sampled run), and each ``--claim``, certified. Theorems 2, 3
        and Proposition 1 depend on the plant and are reported."""
        groups = (self.hypotheses.H1, self.hypotheses.H2, self.hypotheses.H3, self.theorem1)
        wanted = {Status.CERTIFIED} if self.rigorous is not None else {Status.SAMPLED}
        return all(g.status in wanted for g in groups) and all(c.status is Status.CERTIFIED for c in self.claims)

    @property
    def refuted(self) -> bool:
        groups = (self.hypotheses.H1, self.hypotheses.H2, self.hypotheses.H3, self.theorem1)
        return any(g.status is Status.REFUTED for g in groups)

    def to_dict(self) -> dict:
        out = header("check")
        fields = dataclasses.asdict(dataclasses.replace(self, certificate=None))
        del fields["certificate"]
        out.update(plain(fields))
        out["input"] = self.input.to_dict()
        h1 = out["hypotheses"]["H1"]
        h1["value"] = self.hypotheses.H1.value
        for c in SHOWN:
            c.record(out).setdefault("statuses", {})[c.key] = c.record(self).value_status(c.key).value
        return out

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(), indent=2, **kwargs)

    @classmethod
    def from_dict(cls, data: dict) -> CheckResult:
        """The result whose :meth:`to_dict` is ``data`` (JSON of this format; ``certificate`` is not in it).
        :class:`~certify.core.records.RecordError` names what is not."""
        fields = copy.deepcopy(fields_of("check", data))  # a copy, to take the derived fields out of
        if isinstance(fields.get("hypotheses"), dict) and isinstance(fields["hypotheses"].get("H1"), dict):
            fields["hypotheses"]["H1"].pop("value", None)  # derived: the counterexample's value (H1.value)
        statuses = {}
        for c in SHOWN:
            group = c.record(fields)
            if isinstance(group, dict) and isinstance(group.get("statuses"), dict):
                statuses[c.path] = group.pop("statuses")
        result = from_plain(cls, fields)
        for c in SHOWN:
            said, carried = statuses.get(c.path, {}).get(c.key), c.record(result).value_status(c.key).value
            if said != carried:
                raise RecordError(f"{c.path}.statuses.{c.key}: {said!r}, but its record's status is {carried!r}")
        return result


def carries_v(synthesis: dict | None) -> bool:
    """Whether a synthesis record (``Synthesis.to_dict``) holds a ``V`` to sample and prove: one ``found``, or the
    last ``V`` of a synthesis whose rounds ran out (``not_converged``, a candidate; docs/theory.md §1.3)."""
    return synthesis is not None and synthesis.get("status") in ("found", "not_converged") and "theta" in synthesis


def plain(obj):
    """A JSON-ready copy: enums to values, numpy scalars and arrays to Python numbers and lists,
    tuples to lists, NaN and infinities to None."""
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [plain(v) for v in obj]
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj
