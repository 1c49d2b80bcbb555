"""Array namespaces the formulas run on: float64 (sampling, simulation), 50-digit mpmath
(confirmation), and intervals with outward rounding (proofs)."""
