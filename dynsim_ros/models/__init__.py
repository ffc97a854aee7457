"""
Plant models, ROS-free, in SI units.

``MODELS`` maps each plant name to its class; :func:`make_model` builds one
from parameter values and says which names are valid when given a wrong one.
"""

from dynsim_ros.models.aircraft_pitch import AircraftPitch
from dynsim_ros.models.base import Model
from dynsim_ros.models.lti import LTI
from dynsim_ros.models.table import Table
from dynsim_ros.models.tank import Tank
from dynsim_ros.models.two_tank import TwoTank

MODELS = {cls.name: cls for cls in (Tank, TwoTank, Table, AircraftPitch, LTI)}

__all__ = ['MODELS', 'Model', 'make_model']


def make_model(name, values=None):
    """
    Build the model called ``name`` from parameter values.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid names.
    dynsim_ros.settings.params.ParameterError
        For a bad parameter.

    """
    try:
        cls = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown plant '{name}'; valid plants: {', '.join(MODELS)}") from None
    return cls(**(values or {}))
