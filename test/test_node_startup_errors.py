"""A typo in a node parameter at start is one clear error line and exit status 2."""

from concurrent.futures import ThreadPoolExecutor
import signal
import subprocess

from conftest import installed
import pytest

pytestmark = pytest.mark.ros

# (executable, misspelt parameter, the parameter the user meant)
CASES = (
    ('tank_plant', 'aera', 'area'),
    ('table_plant', 'stifness', 'stiffness'),
    ('sensor', 'nois_stddev', 'noise_stddev'),
    ('controller', 'kpp', 'kp'),
    ('signal', 'profil', 'profile'),
)


def _start(case):
    """Start one executable with the misspelt parameter; return the finished process."""
    exe, typo, _ = case
    return subprocess.run([installed(exe), '--ros-args', '-p', f'{typo}:=1.0'],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope='module')
def results():
    """Run every case once, in parallel."""
    with ThreadPoolExecutor(max_workers=3) as pool:
        return dict(zip(CASES, pool.map(_start, CASES)))


@pytest.mark.parametrize('case', CASES, ids=[c[0] for c in CASES])
def test_unknown_parameter_is_refused(results, case):
    """The node names the unknown parameter and lists the real one, exit status 2."""
    exe, typo, meant = case
    proc = results[case]
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if 'error:' in line]
    assert len(errors) == 1, proc.stderr
    assert errors[0].startswith(f'{exe}: error: ')
    assert f"'{typo}'" in errors[0] and 'unknown parameter' in errors[0]
    assert meant in errors[0]


def test_controller_accepts_other_types_parameters():
    """A pid gain given to a lead_lag controller is a warning, not an error."""
    proc = subprocess.Popen(
        [installed('controller'), '--ros-args', '-p', 'type:=lead_lag', '-p', 'kp:=2.0'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=3)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "'kp' belongs to controller type 'pid'" in out + err
