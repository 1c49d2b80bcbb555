"""The paper's theorems, one module each (issue 30, item 1): the conditions of a theorem written once over the
array namespace, its constants as specifications (:mod:`.specification`, all of them in :mod:`.constants`) and
what it assembles from them (``lambda0``, the settling-time bound) (docs/theory.md §2-5).

- :mod:`.hypotheses`: H1-H3 of Theorem 1 on the sphere of ``R^r`` (``c``, ``V > 0``, ``H2``, ``v1``);
- :mod:`.theorem1`: ``W = A V^{3/2} - z_r xi`` on the sphere of ``R^{r+1}`` (``A_pos``, ``A_dec``, ``A_c``,
  ``d``, the control gain ``K``);
- :mod:`.flow`: the flow condition ``Wdot + d' W^{2/3} + load <= 0`` of every theorem and its slack;
- :mod:`.theorem2`: ``phi*``, ``c2``, ``lambda0`` and the settling-time bound;
- :mod:`.theorem3`: the flow margin ``m``, ``1/lambda0``, the reset jump and condition (R);
- :mod:`.prop1`: the flow margin ``m'``, ``Phi*`` and ``Phi``;
- :mod:`.rounding`: plant-level numbers in exact rationals, rounded to the float on the safe side.

A condition takes what the controller gives at points of a sphere -- :class:`~controllers.hong.ControllerTerms`
on the sphere of ``R^r``, :class:`~controllers.host.HostTerms` on that of ``R^{r+1}`` -- and returns an array
over the same namespace: float64 for the sampled stage, the synthesis, the tuning and the simulations,
50-digit mpmath to confirm counterexamples, intervals for the proofs. The paper's constants are extrema of
these over the sphere; each ratio is homogeneous of degree 0, each inequality of one degree, so the sphere
decides them everywhere (docs/theory.md §0).
"""
