"""The rigorous stage: interval branch-and-bound over the whole sphere, and re-checkable certificates."""
