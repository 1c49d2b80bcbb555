"""Closed-loop simulation of the paper's loops and confirmation of certificates."""
