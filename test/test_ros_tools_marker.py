"""The ros_tools rule: a missing ROS tool skips a test, but fails it under CI=true."""

from conftest import require_ros_tools, ROS_TOOLS_INSTALL
import pytest


def _outcome(*names):
    """Return what require_ros_tools(*names) raised (skip and fail included), or None."""
    try:
        require_ros_tools(*names)
    except BaseException as err:  # noqa: B902 pytest's skip/fail are not Exceptions
        return err
    return None


def test_a_missing_tool_skips_with_the_install_command(monkeypatch):
    monkeypatch.delenv('CI', raising=False)
    outcome = _outcome('sys', 'no_such_tool_xyz')
    assert isinstance(outcome, pytest.skip.Exception), outcome
    assert 'needs no_such_tool_xyz' in str(outcome) and ROS_TOOLS_INSTALL in str(outcome)


def test_a_missing_tool_fails_under_ci(monkeypatch):
    monkeypatch.setenv('CI', 'true')
    outcome = _outcome('no_such_tool_xyz')
    assert isinstance(outcome, pytest.fail.Exception), outcome
    assert 'CI=true and a ROS tool is missing' in str(outcome)


def test_present_tools_pass(monkeypatch):
    monkeypatch.setenv('CI', 'true')
    assert _outcome('sys', 'yaml') is None
