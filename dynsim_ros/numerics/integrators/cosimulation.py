"""
``fmu_cosimulation``: a model that steps itself, one step of the frame per frame.

A Co-Simulation FMU carries its own solver; the host only sets its inputs
and asks it to advance by one communication step.  This method does that
once per frame, with the input the policy gives at the frame start held
over the frame.  It has no states of the host's to integrate, so it has no
order and no stability region of its own.
"""

from dynsim_ros.numerics.integrators.base import Integrator


class FMUCoSimulation(Integrator):
    """One ``model.do_step(t, h, u)`` per frame, ``u`` held from the frame start."""

    name = 'fmu_cosimulation'
    order = 0
    stage_times = (0.0,)
    steps_model = True

    def step(self, model, t, x, h, u_at):
        """Let the model advance itself from ``t`` to ``t + h``."""
        return model.do_step(t, h, u_at(0.0))

    def characteristic_polynomial(self, z):
        """Raise: the model's own solver decides its stability."""
        raise NotImplementedError("integrator 'fmu_cosimulation' leaves stability to the "
                                  "model's own solver")
