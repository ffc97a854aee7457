"""
Fixed-step, real-time-oriented integrators and a registry by name.

:func:`make_integrator` builds one by name; a wrong name gets an error that
lists the valid ones.  The names are part of the product's interface.
The step-size stability check is :mod:`dynsim_ros.numerics.integrators.stability`.
"""

from dynsim_ros.numerics.integrators.adams_bashforth import AB2, AB3, AB4
from dynsim_ros.numerics.integrators.base import Integrator, IntegratorError
from dynsim_ros.numerics.integrators.cosimulation import FMUCoSimulation
from dynsim_ros.numerics.integrators.rtam import RTAM2
from dynsim_ros.numerics.integrators.runge_kutta import (
    Euler, Heun, KuttaRK3, Midpoint, RealTimeRK3, RK4)
from dynsim_ros.numerics.integrators.zoh import ZeroOrderHold
from dynsim_ros.params.spec import lookup

INTEGRATORS: dict[str, type[Integrator]] = {cls.name: cls for cls in (
    Euler, Midpoint, Heun, RealTimeRK3, KuttaRK3, RK4, AB2, AB3, AB4, RTAM2, ZeroOrderHold,
    FMUCoSimulation)}

#: The methods that integrate a model's ``f`` on the host: every one but those that
#: let a model step itself (``fmu_cosimulation``), which have no stability polynomial.
HOST_INTEGRATORS: dict[str, type[Integrator]] = {
    name: cls for name, cls in INTEGRATORS.items() if not cls.steps_model}

__all__ = ['HOST_INTEGRATORS', 'INTEGRATORS', 'Integrator', 'IntegratorError',
           'make_integrator']


def make_integrator(name: str) -> Integrator:
    """
    Return a new integrator called ``name``.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid names.

    """
    return lookup(INTEGRATORS, name, 'integrator')()
