"""What every stage shares: results and statuses, the sphere samplers, local refinement."""
