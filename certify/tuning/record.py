"""A tuning as plain data: the JSON of ``certify tune`` and the tuning section of the main job's report, typed as
:class:`TuningRecord` (written by :meth:`~TuningRecord.to_dict`, read back by :meth:`~TuningRecord.from_dict`).

Changelog of the ``tuning`` format (its number: certify/core/formats.py):
  1. first version.
  2. ``kind``: ``"tuning"`` (by which ``certify confirm`` tells a tuning from a check); the ``certificate`` is a
     check of its own format (certify/core/results.py).
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass

from certify.core.records import RecordError, fields_of, from_plain, header, record_of
from certify.core.results import CheckResult, plain

from .admissible import Tuning

__all__ = ["THEOREM_NAMES", "TunedRecord", "TuningRecord", "tuning_record", "tuning_to_dict"]

THEOREM_NAMES = {"theorem3": "Theorem 3", "prop1": "Proposition 1", "theorem2": "Theorem 2"}


def _constants(t: Tuning) -> dict:
    """The certified (or, without the rigorous stage, sampled) constants the tuning's theorem rests on; a key
    ending in ``_sampled`` is sampled in either case (``delta0``, ``delta0'``: the proof is of ``rho < delta0``,
    by the flow margin, docs/theory.md §4, §5)."""
    res, c = t.certificate, t.certified
    hyp, t1 = res.hypotheses, res.theorem1
    th = getattr(res, c.theorem)
    out = dict(c=hyp.H1.c, v1=hyp.H3.v1, A=t1.A, d=t1.d, d_prime=th.decay, lambda0=c.lambda0)
    if c.theorem == "prop1":
        out.update(flow_margin=th.flow_margin, delta0_prime_sampled=th.delta0, Phi_star=th.Phi_star)
    elif c.theorem == "theorem3":
        out.update(flow_margin=th.flow_margin, delta0_sampled=th.delta0, reset_margin=th.reset_margin)
    else:
        out.update(phi_star=th.phi_star, c2=th.c2)
    return out


@dataclass(frozen=True)
class TunedRecord:
    """The loop a tuning found (:class:`~.certification.Certified`): its gains, ``lambda0`` (also written as
    ``lambda``), the settling-time and control bounds, the constants its theorem rests on, its check."""

    gains: tuple[float, ...]
    kP: float
    kI: float
    lyapunov: str
    decay_fraction: float
    status: str
    lambda0: float | None
    lambda0_sampled: float | None
    delta0: float | None
    settling_time_bound: float | None
    control_bound: float | None
    control_status: str
    constants: dict
    certificate: CheckResult


_LOOP = [f.name for f in dataclasses.fields(TunedRecord)]


@dataclass(frozen=True)
class TuningRecord:
    """Everything a tuning says (:class:`~.admissible.Tuning`): the theorem, the loop found (``loop``, ``None``
    when none was), why the stronger theorems fail, condition (R), the trade-off, the search, and the simulated
    confirmation when one was run (``certify tune --confirm``; docs/theory.md §8)."""

    found: bool
    order: int | None
    theorem: str | None
    theorem_name: str | None
    message: str
    objective: str
    plant: dict
    loop: TunedRecord | None
    stronger: tuple[dict, ...]
    reset_condition: dict | None
    pareto: dict | None
    tried: tuple[dict, ...]
    search: dict | None
    levels: tuple[tuple, ...]
    seconds: float
    confirmation: dict | None = None

    def fields(self) -> dict:
        """The tuning's JSON fields (no header): the loop's fields in line after ``plant``, ``confirmation`` last
        and only when there is one (the tuning section of a report reads these)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "loop":
                out.update(_loop_fields(value))
            elif f.name == "confirmation":
                out.update({} if value is None else {f.name: value})  # as the simulation gave it
            else:
                out[f.name] = plain(value)
        return out

    def to_dict(self) -> dict:
        """The JSON of ``certify tune --json``: the registry's header, then :meth:`fields`."""
        return {**header("tuning"), **self.fields()}

    @classmethod
    def from_fields(cls, data: dict) -> TuningRecord:
        """The record whose :meth:`fields` are ``data`` (as a tuning report holds them)."""
        if not isinstance(data, dict):
            raise RecordError(f"a tuning is an object, got {type(data).__name__}")
        rest = {k: v for k, v in data.items() if k not in _LOOP and k != "lambda"}
        if "gains" not in data:  # no loop found
            return from_plain(cls, dict(rest, loop=None))
        loop = {k: v for k, v in data.items() if k in _LOOP}
        if "certificate" not in loop:
            raise RecordError("TuningRecord.loop: a tuning with a loop has a `certificate`")
        check = CheckResult.from_dict(loop.pop("certificate"))
        return record_of(cls, rest, loop=record_of(TunedRecord, loop, "TuningRecord.loop", certificate=check))

    @classmethod
    def from_dict(cls, data: dict) -> TuningRecord:
        """The record whose :meth:`to_dict` is ``data``; :class:`~certify.core.records.RecordError` names what is
        not (another kind, an earlier format, a field of the wrong kind)."""
        return cls.from_fields(fields_of("tuning", data))


def _loop_fields(loop: TunedRecord | None) -> dict:
    if loop is None:
        return {}
    out = {}
    for name in _LOOP:
        value = getattr(loop, name)
        if name == "lambda0":
            out["lambda"] = plain(value)  # the time scale lambda the loop runs at: lambda0
        out[name] = value.to_dict() if name == "certificate" else plain(value)
    return out


def tuning_record(t: Tuning) -> TuningRecord:
    """The record of a tuning: its numbers as JSON has them (plain Python numbers, lists; NaN as ``None``)."""
    c = t.certified
    loop = None
    if c is not None:
        loop = TunedRecord(
            gains=tuple(plain(list(c.gains))),
            kP=plain(c.kP),
            kI=plain(c.kI),
            lyapunov=c.lyapunov,
            decay_fraction=plain(c.decay_fraction),
            status=c.status,
            lambda0=plain(c.lambda0),
            lambda0_sampled=plain(c.lambda0_sampled),
            delta0=plain(c.delta0),
            settling_time_bound=plain(c.settling_time_bound),
            control_bound=plain(c.control_bound),
            control_status=c.control_status,
            constants=plain(_constants(t)),
            certificate=c.result,
        )
    plant = t.plant
    return TuningRecord(
        found=t.found,
        order=t.order,
        theorem=t.theorem,
        theorem_name=THEOREM_NAMES.get(t.theorem),
        message=t.message,
        objective=t.objective,
        plant=plain(dict(asdict(plant), rho=plant.rho)),  # PlantBounds' own names, as in a check's input
        loop=loop,
        stronger=tuple(dict(theorem=name, name=THEOREM_NAMES[name], reason=why) for name, why in t.stronger),
        reset_condition=plain(t.reset),
        pareto=plain(t.pareto),
        tried=tuple(plain(list(t.tried))),
        search=plain(t.search),
        levels=tuple(tuple(level) for level in plain([list(level) for level in t.levels])),
        seconds=t.seconds,
    )


def tuning_to_dict(t: Tuning) -> dict:
    """Everything a tuning says, JSON-ready (:meth:`TuningRecord.fields`, no header): the theorem, its constants,
    ``lambda0``, the settling-time and control bounds, why the stronger theorems fail, condition (R), the trade-off
    and the search."""
    return tuning_record(t).fields()
