"""The paper's statements the main job checks, each with the verdict of this run (docs/theory.md §9).

A statement quotes the paper where its printed numbering puts it (Section II-D1, Theorem 1,
eq. (11), ...), says what this run found (``confirmed``, ``refuted``, ``uncertified``,
``not tested``) or, for a typo or gap the tool repairs, ``corrected`` with the corrected text.
Verdicts on claims come from statuses and simulations; a ``refuted`` is backed by a
counterexample, a Farkas certificate or a simulated run, named in the evidence.
"""

from __future__ import annotations

from certify.core.results import CheckResult, Status, carries_v
from reports.model import Statement, Verdict
from reports.text import gains as fmt_gains
from reports.text import number, point
from reports.verdict import controller_name

__all__ = ["statements", "corrections"]


def corrections(reference: CheckResult) -> list[Statement]:
    """The paper's typos and gaps, each with the corrected statement the tool uses."""
    h2, t3 = reference.hypotheses.H2, reference.theorem3
    return [
        Statement(
            "Section II-D1 (Hong's controller)",
            "V1 = V0^lambda / lambda with lambda = 2/(2r-1)",
            Verdict.CORRECTED,
            evidence="the paper's own identity 1 - lambda = beta_{r-1}/(1 + beta_{r-1}) and the degree of V1 "
            "require it "
            "(docs/theory.md §9.1)",
            correction="lambda = 2/(2r+1) = 1/(1 + beta_{r-1})",
        ),
        Statement(
            "Theorem 1, condition (ii)",
            "z -> d_r V1(z) u0(z) is non negative",
            Verdict.CORRECTED,
            evidence=f"the proof needs (kP - 1) d_r V1 u0 <= 0; H2 for the reference tuning: {h2.status.value} "
            "(docs/theory.md §9.2)",
            correction="d_r V1 u0 <= 0 (non-positive)",
        ),
        Statement(
            "Section II-D2 (Modified Hong's controller)",
            "the power alpha_r/beta_{r-1} inside w_r",
            Verdict.CORRECTED,
            evidence="with it W_r and d_r V1 lack the degrees Theorem 1 needs; the commented form of the "
            "paper's source "
            "is consistent (docs/theory.md §9.3)",
            correction="the power belongs to u0 = -l_r sig(w_r)^(alpha_r/beta_{r-1}) only",
        ),
        Statement(
            "Proof of Theorem 2 (Section II-B, after eq. (7))",
            "Wdot <= -(d/2) W^(1/2)",
            Verdict.CORRECTED,
            evidence="|d_xi W| and W^(2/3) have the same degree, as eq. (7) uses (docs/theory.md §9.4)",
            correction="Wdot <= -(d/2) W^(2/3)",
        ),
        Statement(
            "Theorem 3 and its proof (Section II-C)",
            "lambda0 = max(phibar/phi*, 1/(gamma_d gamma~)); the reset jump is bounded by D0 gamma~",
            Verdict.CORRECTED,
            evidence="the reset jump does not shrink with lambda or gamma~, so the gain condition (R) is "
            "tested: reference "
            f"tuning m_R = {number(t3.reset_margin, 4)} ({t3.status.value}) (docs/theory.md §9.5)",
            correction="lambda0 = max(phibar/phi*, gammabar/(gamma_d gamma~)); the reset condition (R) "
            "d' - c2 (gamma_M/gamma_d) kI v1 > 0 on the gains",
        ),
        Statement(
            "Proposition 1, eq. (11)",
            "u_st = k_P u0(D_lambda z) - k_I int_0^(lambda t) d_r V1 ds) / gamma_d (a parenthesis missing)",
            Verdict.CORRECTED,
            evidence="the whole bracket is divided by gamma_d, as the proof uses (docs/theory.md §9.6)",
            correction="u_st = (k_P u0(D_lambda z) - k_I int_0^(lambda t) d_r V1(D_lambda z(s)) ds) / gamma_d",
        ),
        Statement(
            "Theorem 3 (the integral over [[lambda t], lambda t])",
            "[x], not defined",
            Verdict.CORRECTED,
            evidence="the integral restarts at the instants n / lambda (docs/theory.md §9.7)",
            correction="[x] is the floor: the largest integer not greater than x",
        ),
        Statement(
            "Theorem 1 (Section II-A), used in Section II-D2",
            "V1 is C^1 away from 0, here for the modified Hong controller",
            Verdict.REFUTED,
            "u0 and d_r V1 jump across the switching surface z_r = v_{r-1}; the rigorous stage carries one shared "
            "Filippov parameter there instead (docs/theory.md §7, §9.8)",
        ),
    ]


def _h1_verdict(c: CheckResult) -> tuple[Verdict, str]:
    h1 = c.hypotheses.H1
    if h1.status is Status.REFUTED and h1.counterexample is not None:
        ce = h1.counterexample
        return Verdict.REFUTED, (
            f"H1 fails at z = {point(ce.point, 5)}: V1dot / V1^(1/2) = {ce.value_high_precision} >= 0 (50 digits)"
        )
    verdict = Verdict.CONFIRMED if h1.status is Status.CERTIFIED else Verdict.UNCERTIFIED
    return verdict, f"H1 {h1.status.value}, c = {number(h1.c, 4)}"


def _family_verdict(c: CheckResult) -> tuple[Verdict, str]:
    """Refuted only by an exactly checked Farkas certificate; confirmed only when the hypotheses Theorem 1 uses at
    this ``kP`` are certified (H1 and H3; H2 too when ``kP > 1``, docs/theory.md §2)."""
    h, syn = c.hypotheses, c.synthesis
    if not carries_v(syn):
        verdict = Verdict.REFUTED if h.H1.status is Status.REFUTED else Verdict.UNCERTIFIED
        tried = [a for a in syn.get("search", ()) if a.get("farkas_bound") is not None]
        if tried and len(tried) == len(syn["search"]):  # every family of the search refuted by its certificate
            bounds = ", ".join(f"{a['family']} {number(a['farkas_bound'], 4)}" for a in tried)
            return verdict, f"every family tried is refuted by an exact Farkas certificate (bounds {bounds})"
        return verdict, f"synthesis {syn['status']}: {syn['message']}"
    found = syn["status"] == "found"
    what = "the synthesised V" if found else "the candidate V (synthesis not converged)"
    if h.H1.status is Status.REFUTED:
        return Verdict.REFUTED, f"{what} fails H1 at z = {point(h.H1.counterexample.point, 5)}"
    proved = all(g.status is Status.CERTIFIED for g in h.needed(c.input.kP))
    rate = (
        f"V found with decay rate {number(syn['rate'], 3)} (Vdot <= -rate V on samples)"
        if found
        else f"candidate V (synthesis not converged) with decay rate {number(syn['rate'], 3)} at the LP's points, "
        f"{syn['violations']} violations of Vdot <= -(rate/2) V or of the floor eps/2 in its last fresh batch"
    )
    text = f"{rate}; H1 {h.H1.status.value} (c = {number(h.H1.c, 4)})"
    if h.H2.status is not Status.CERTIFIED and c.input.kP <= 1:
        text += f"; H2 {h.H2.status.value}, not needed at kP = 1 (Theorem 1 uses it through kP - 1 only)"
    return (Verdict.CONFIRMED if proved else Verdict.UNCERTIFIED), text


def _runs(paper_runs: list) -> list[Statement]:
    out = []
    for controller in dict.fromkeys(s["controller"] for s in paper_runs):
        runs = [s for s in paper_runs if s["controller"] == controller]
        ok = all(s.get("converged") for s in runs)
        evidence = "; ".join(
            f"{s['loop']}: {'converged' if s.get('converged') else 'not converged'}, final max |z_i| = "
            f"{number(max(s['final_abs_z']), 3)}"
            for s in runs
        )
        h, T = number(runs[0]["h"]), number(runs[0]["T"])
        out.append(
            Statement(
                "Section III (Simulations), Figures 1-6",
                f"the paper's runs converge with {controller_name(controller)}",
                Verdict.CONFIRMED if ok else Verdict.REFUTED,
                f"explicit Euler, h = {h}, {T} s: {evidence}",
            )
        )
    return out


def _claims(checks, synthesised, reference, confirmation, tuning) -> tuple[list[Statement], list[Statement]]:
    """The statements before the paper's runs (the hypotheses for the paper's tuning and the reference's Theorem 1)
    and those after them (the confirmation and the tuning search)."""
    hong, mh, mhv = checks["hong"], checks["modified-hong"], checks["modified-hong-v"]
    t1 = reference.theorem1
    out = [
        Statement(
            "Section II-D2 (Modified Hong's controller)",
            "modified Hong (as printed) satisfies the hypotheses of Theorem 1",
            *_h1_verdict(mh),
        ),
        Statement(
            "Section III (Simulations)",
            "the simulation tuning l = (1, 1, 4, 8) satisfies the hypotheses of Theorem 1 with Hong's V1",
            *_h1_verdict(hong),
        ),
        Statement("Section III (Simulations)", "... with the v-reading of modified Hong", *_h1_verdict(mhv)),
        Statement(
            "Section III (Simulations)",
            "... with some V1 = (F + W_r)^lam / lam of the synthesised family (Hong's u0; this tool's own search)",
            *_family_verdict(synthesised["hong"]),
        ),
        Statement(
            "Section III (Simulations)",
            "... with some V1 of the synthesised family and the v-reading of modified Hong's u0 (this tool's search)",
            *_family_verdict(synthesised["modified-hong-v"]),
        ),
        Statement(
            "Theorem 1",
            "HOST stabilises the chain (reference tuning r = 2, Hong, l = (1, 2))",
            Verdict.CONFIRMED if t1.status is Status.CERTIFIED else Verdict.UNCERTIFIED,
            f"Theorem 1 {t1.status.value}: A = {number(t1.A, 6)}, d = {number(t1.d, 6)}",
        ),
    ]
    later = []
    if confirmation:
        env = all(s.get("envelope_ok") for s in confirmation)
        later.append(
            Statement(
                "Theorem 2",
                "trajectories respect the certified decay envelope (reference tuning)",
                Verdict.CONFIRMED if env else Verdict.REFUTED,
                "; ".join(
                    f"within the envelope: {'yes' if s.get('envelope_ok') else 'no'}, settling "
                    f"{number(s.get('settling_time'), 4)} s <= bound {number(s.get('settling_time_bound'), 4)} s"
                    for s in confirmation
                ),
            )
        )
    return out, later + _tuning_claims(tuning)


def _tuning_claims(tuning: dict) -> list[Statement]:
    """What the tuning search for the paper's plant found: the plant's theorem, and condition (R)."""
    theorem = tuning.get("theorem_name") or "no theorem"
    proved = tuning.get("found") and tuning.get("status") == "certified"
    plant_theorem = tuning.get("theorem") in ("prop1", "theorem3")
    evidence = tuning["message"]
    if tuning.get("found"):
        evidence = (
            f"{theorem} {tuning['status']} for l = {fmt_gains(tuning['gains'])}, kP = {number(tuning['kP'])}, "
            f"kI = {number(tuning['kI'])}, d' = {number(tuning['decay_fraction'])} d, lambda0 = "
            f"{number(tuning['lambda0'], 4)} (the tool's search, r = 2)"
        )
    reset = tuning.get("reset_condition") or {}
    return [
        Statement(
            "Proposition 1 / Theorem 3",
            "the HOST controller handles a chain whose gain gamma varies in [gamma_m, gamma_M] (the paper's plant, "
            "rho = 1/6), for some tuning",
            Verdict.CONFIRMED if proved and plant_theorem else Verdict.UNCERTIFIED,
            evidence,
        ),
        Statement(
            "Theorem 3",
            "some tuning satisfies the reset condition (R) together with the flow condition (the resets do not undo "
            "the decrease; docs/theory.md §4)",
            Verdict.CONFIRMED if reset.get("holds") else Verdict.UNCERTIFIED,
            "the tool's search (sampled): " + reset.get("text", "not searched"),
        ),
    ]


def statements(checks, synthesised, reference, paper_runs, confirmation, tuning) -> list[Statement]:
    """Every statement the main job reports: the corrections, the hypotheses for the paper's tuning (``checks`` and
    ``synthesised`` by controller) and the reference, the paper's runs, then the confirmation and the tuning
    search."""
    before, after = _claims(checks, synthesised, reference, confirmation=confirmation, tuning=tuning)
    return corrections(reference) + before + _runs(paper_runs) + after
