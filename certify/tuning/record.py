"""A tuning as plain data: the JSON of ``certify tune`` and the tuning section of the main job's report."""

from __future__ import annotations

from dataclasses import asdict

from certify.core.results import plain

from .admissible import Tuning

__all__ = ["THEOREM_NAMES", "tuning_to_dict"]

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


def tuning_to_dict(t: Tuning) -> dict:
    """Everything a tuning says, JSON-ready: the theorem, its constants, ``lambda0``, the settling-time and
    control bounds, why the stronger theorems fail, condition (R), the trade-off and the search."""
    c = t.certified
    found = {}
    if c is not None:
        found = dict(
            gains=list(c.gains),
            kP=c.kP,
            kI=c.kI,
            lyapunov=c.lyapunov,
            decay_fraction=c.decay_fraction,
            status=c.status,
            **{"lambda": c.lambda0},
            lambda0=c.lambda0,
            lambda0_sampled=c.lambda0_sampled,
            delta0=c.delta0,
            settling_time_bound=c.settling_time_bound,
            control_bound=c.control_bound,
            control_status=c.control_status,
            constants=_constants(t),
            certificate=c.result.to_dict(),
        )
    plant = t.plant
    return plain(
        dict(
            found=t.found,
            order=t.order,
            theorem=t.theorem,
            theorem_name=THEOREM_NAMES.get(t.theorem),
            message=t.message,
            objective=t.objective,
            plant=dict(asdict(plant), rho=plant.rho),  # PlantBounds' own names, as in a check's input
            **found,
            stronger=[dict(theorem=name, name=THEOREM_NAMES[name], reason=why) for name, why in t.stronger],
            reset_condition=t.reset,
            pareto=t.pareto,
            tried=list(t.tried),
            search=t.search,
            levels=[list(level) for level in t.levels],
            seconds=t.seconds,
        )
    )
