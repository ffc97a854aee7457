"""Numerics: integrators, input policies, signals, the fixed-step simulation, open-loop runs."""
