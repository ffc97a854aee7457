"""
Discrete controllers (PID, lead-lag, transfer function), ROS-free.

``CONTROLLER_TYPES`` maps each type name to its class;
:func:`make_controller` builds one from parameter values and lists the valid
types when given a wrong one.
"""

from dynsim_ros.control.base import COMMON_PARAMETERS, Controller
from dynsim_ros.control.lead_lag import LeadLag
from dynsim_ros.control.pid import PID
from dynsim_ros.control.transfer_function import TransferFunction
from dynsim_ros.params.spec import lookup

CONTROLLER_TYPES = {cls.name: cls for cls in (PID, LeadLag, TransferFunction)}

__all__ = ['COMMON_PARAMETERS', 'CONTROLLER_TYPES', 'Controller', 'LeadLag', 'PID',
           'TransferFunction', 'controller_class', 'make_controller']


def controller_class(type_name):
    """
    Return the controller class of a type name.

    Raises
    ------
    ValueError
        For an unknown type; the message lists the valid types.

    """
    return lookup(CONTROLLER_TYPES, type_name, 'controller type', 'types')


def make_controller(type, values=None):  # noqa: A002 (the name the node parameter has)
    """
    Build a controller of type ``type`` from parameter values.

    Raises
    ------
    ValueError
        For an unknown type; the message lists the valid types.
    dynsim_ros.params.spec.ParameterError
        For a bad parameter.

    """
    return controller_class(type)(**(values or {}))
