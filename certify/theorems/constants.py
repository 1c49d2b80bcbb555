"""Every constant of the theorems, one :class:`~.specification.Specification` each, by the module of its theorem
(:mod:`certify.theorems`; docs/theory.md §2-5): the extremum of ``f = num / den`` over a sphere.

====================  =====  =============================================================================  ===========
constant              sense  f                                                                              sphere
====================  =====  =============================================================================  ===========
``c`` (H1)            min    ``-V1dot / V1^{1/2}``                                                          ``R^r``
``V`` (positivity)    min    ``V`` (a synthesised ``V`` is positive only if proved)                         ``R^r``
``H2``                max    ``d_r V1 u0`` (factored, ``<= 0``)                                             ``R^r``
``v1`` (H3)           max    ``|d_r V1|``                                                                   ``R^r``
``A_pos``             max    ``z_r xi / V^{3/2}``                                                           ``R^{r+1}``
``A_dec``             max    ``b / (-a)``                                                                   ``R^{r+1}``
``A_c``               max    ``b / ((3/2) c V^{1/2} V1^{1/2})`` (``c``: H1's certified one)                 ``R^{r+1}``
``d`` (Theorem 1)     min    ``-Wdot / W^{2/3}``                                                            ``R^{r+1}``
``c2``                max    ``|d_xi W| / W^{2/3}``                                                         ``R^{r+1}``
``K`` (control)       max    ``(kP |u0| + |xi|) / W^{1/3}``                                                 ``R^{r+1}``
``phi*`` (Theorem 2)  min    ``(-Wdot - d' W^{2/3}) / |d_xi W|``                                            ``R^{r+1}``
``m`` (Th 3, (F))     min    ``(-Wdot - d' W^{2/3} - rho (kP |d_r W u0| + kI |d_xi W d_r V1|)) / W^{2/3}``  ``R^{r+1}``
``1/lambda0`` (Th 3)  min    ``(-Wdot - d' W^{2/3} - rho (...)) / (unit |d_xi W|)``                         ``R^{r+1}``
``m'`` (Prop 1)       min    ``(-Wdot - d' W^{2/3} - rho |d_r W (kP u0 + xi)|) / W^{2/3}``                  ``R^{r+1}``
``Phi*`` (Prop 1)     min    ``(-Wdot - d' W^{2/3} - rho |d_r W (kP u0 + xi)|) / |d_xi W|``                 ``R^{r+1}``
====================  =====  =============================================================================  ===========

``m`` and ``m'`` are the flow margins at the plant's ``rho``: ``rho < delta0`` (``delta0'``) iff ``m > 0``
(``m' > 0``) on the whole sphere; their denominator ``W^{2/3}`` never vanishes, unlike the ratio's
(docs/theory.md §4, §5).
"""

from __future__ import annotations

from . import hypotheses, prop1, theorem1, theorem2, theorem3
from .specification import Constant, Specification

__all__ = ["SPECIFICATIONS"]

_BY_CONSTANT = {
    s.constant: s for module in (hypotheses, theorem1, theorem2, theorem3, prop1) for s in module.SPECIFICATIONS
}

# In the order of the enum (the order a certificate's error names them in).
SPECIFICATIONS: dict[Constant, Specification] = {k: _BY_CONSTANT[k] for k in Constant}
