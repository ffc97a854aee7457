"""
Plant models, ROS-free, in SI units.

``MODELS`` maps each plant name to its class: it is the plant registry, from
which the plant executables, their entry points and ``simulate``'s choices
are made (a new plant is its model file plus one entry here).
:func:`model_class` and :func:`make_model` say which names are valid when
given a wrong one.
"""

from dynsim_ros.models.aircraft_pitch import AircraftPitch
from dynsim_ros.models.base import Model
from dynsim_ros.models.fmu import FMUModel
from dynsim_ros.models.lti import LTI
from dynsim_ros.models.table import Table
from dynsim_ros.models.tank import Tank
from dynsim_ros.models.two_tank import TwoTank
from dynsim_ros.params.spec import lookup

MODELS = {cls.name: cls for cls in (Tank, TwoTank, Table, AircraftPitch, LTI, FMUModel)}

__all__ = ['MODELS', 'Model', 'make_model', 'model_class']


def model_class(name):
    """
    Return the model class of the plant called ``name``.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid names.

    """
    return lookup(MODELS, name, 'plant')


def make_model(name, values=None):
    """
    Build the model called ``name`` from parameter values.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid names.
    dynsim_ros.params.spec.ParameterError
        For a bad parameter.

    """
    return model_class(name)(**(values or {}))
