"""The sampled stage: extrema of every constant over finitely many points of the spheres."""
