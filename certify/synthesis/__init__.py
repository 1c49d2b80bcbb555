"""Synthesis of Lyapunov functions by linear programming with cutting planes."""
