"""
Benchmarks of dynsim_ros against bare rclpy and scipy, side by side (issue 11).

Run through ``scripts/bench.sh [--quick] [--only NAME,...]``; not part of the
tests.  Every figure is measured in this run on this machine and printed as
one Markdown table (ratio, dynsim figure, reference figure) after a header
naming the machine and its load, so a run can be pasted into BENCHMARKS.md.

Sections (``--only`` takes their names):

``offline``
    ``open_loop.run`` (the stepping of ``simulate``) on each book example,
    with rk4 and with the fastest integrator, against
    ``scipy.integrate.solve_ivp`` (RK45) at equal accuracy: each at the
    loosest setting (fewest frames, loosest tolerance from a ladder) whose
    largest state error against a DOP853 reference at 1e-13 is within
    ``ACCURACY`` of the state's scale, on the same output times; and ``loop --offline`` per
    scenario against solve_ivp restarted at every controller sample (the
    least a sampled loop asks of a variable-step solver) at the same accuracy.
``cpu``
    CPU per frame of ``table_plant`` (no inputs connected) against a bare
    rclpy timer publishing the same four messages (JointState + 3 Float64),
    at 100 Hz and 1 kHz.
``rate``
    Highest frame rate of ``table_plant`` with 0 slips over the run, with
    ``publish_every`` 1 and 10; and 1 kHz frames with ``substeps`` 10.
``latency``
    Loop latency per hop of each scenario (``loop`` online), with the
    sensor and controller on ``trigger`` timer and event, against a raw
    rclpy ping-pong between two processes (one-way = round trip / 2).
``plants``
    Plants at 100 Hz with 0 slips, one per process (and ``hosts``), with the
    CPU per plant.
``hosts``
    Tank plants at 100 Hz with 0 slips, many in one ``plant_host``, each
    one's ``state`` and the diagnostics subscribed, the value topics not.
``clock``
    Lockstep real-time factor of each scenario: ``scripts/bench_clock.py``
    when present, else ``n/a: no clock yet``.

The hidden sub-commands ``_bare_timer``, ``_pong`` and ``_ping`` are the
reference processes.
"""

import argparse
import math
import os
import pathlib
import platform
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
LIB = ROOT / 'install' / 'dynsim_ros' / 'lib' / 'dynsim_ros'
#: Largest state error, relative to the state's scale, of "equal accuracy".
ACCURACY = 1e-8
#: Frame-count ladder of the fixed-step runs and tolerance ladder of solve_ivp.
FRAMES = (100, 200, 500, 1000, 2000, 5000, 10_000, 20_000)
RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
#: The book's examples: plant, preset, input spec, duration [s].
EXAMPLES = (
    ('tank', 'tank_example_1_2.yaml', 'inflow=const:2.359737e-3', 3600.0),
    ('two_tank', 'two_tank_example_2_9.yaml', 'inflow1=const:2.359737e-3', 3600.0),
    ('table', 'table_example_2_2.yaml', 'force=const:53.37866', 10.0),
    ('aircraft_pitch', 'aircraft_pitch.yaml', 'elevator_cmd=const:0.02', 20.0),
)
SCENARIOS = ('tank', 'table', 'aircraft_pitch')

rows = []


def row(section, what, ours, ref, ratio=None, note=''):
    """Add one line of the result table (and print it at once)."""
    if ratio is None and isinstance(ours, float) and isinstance(ref, float) and ref:
        ratio = ours / ref
    cells = (section, what, _fmt(ratio), _fmt(ours), _fmt(ref), note)
    rows.append(cells)
    print('  ' + ' | '.join(cells), flush=True)


def _fmt(value):
    """Format a figure with 3 significant digits; text as is."""
    if value is None:
        return ''
    if isinstance(value, float):
        return f'{value:.3g}'
    return str(value)


def _best(fun, repeat=3):
    """Return the least CPU time of ``repeat`` calls of ``fun`` [s] and its last result."""
    best, result = math.inf, None
    for _ in range(repeat):
        start = time.process_time()
        result = fun()
        best = min(best, time.process_time() - start)
    return best, result


# ------------------------------------------------------------------ offline

def _model(plant, preset):
    """Return the model of ``plant`` with the preset's parameters."""
    from dynsim_ros.models import make_model
    from dynsim_ros.params.paramfile import load_parameters
    values = load_parameters(str(ROOT / 'config' / preset), plant)
    names = {p.name for p in make_model(plant).parameters}
    return make_model(plant, {k: v for k, v in values.items() if k in names})


def _constant_input(model, spec):
    """Return ``(inputs dict, u(t) vector function)`` of one constant input."""
    from dynsim_ros.numerics.signals import Signal
    name, _, text = spec.partition('=')
    signal_ = Signal(text)
    u = np.zeros(len(model.input_names))
    u[list(model.input_names).index(name)] = signal_(0.0)
    return {name: signal_}, u


def _reference(model, u, times):
    """Return the DOP853 solution at ``times`` (rtol 1e-13)."""
    from scipy.integrate import solve_ivp
    sol = solve_ivp(lambda t, x: model.f(t, x, u), (times[0], times[-1]),
                    model.initial_state(), method='DOP853', rtol=1e-13, atol=1e-15,
                    t_eval=times)
    return sol.y.T


def _error(states, reference):
    """Return the largest error relative to each state's scale."""
    scale = np.maximum(np.abs(reference).max(axis=0), 1e-12)
    return float(np.max(np.abs(states - reference) / scale))


def _open_loop(model, integrator, h, inputs):
    """
    Return ``run(duration)``: ``open_loop.run`` of ``model`` set up as ``simulate`` does.

    Exact input policy; an unstable step runs too (its error then decides).
    """
    from dynsim_ros.numerics import open_loop
    from dynsim_ros.settings.plant_setup import open_loop_setup
    setup = open_loop_setup(model.name, {**model.params, 'integrator': integrator,
                                         'input_policy': 'exact', 'step_size': h,
                                         'allow_unstable': True}, inputs)
    return lambda duration: open_loop.run(setup, duration)


def _fixed_step(model, name, inputs, u, duration):
    """
    Return ``(h, error, frames)`` of the largest step of ``FRAMES`` within ACCURACY.

    None when the method cannot run the model or no rung reaches the accuracy.
    """
    for frames in FRAMES:
        h = duration / frames
        try:
            t, x, _ = _open_loop(model, name, h, inputs)(duration)
        except ValueError:
            return None
        err = _error(x, _reference(model, u, t))
        if err <= ACCURACY:
            return h, err, len(t) - 1
    return None


def _solve_ivp_at(model, u, t, reference):
    """Return ``(seconds, rtol, error)`` of the loosest RK45 rtol of the ladder within ACCURACY."""
    from scipy.integrate import solve_ivp
    scale = np.maximum(np.abs(reference).max(axis=0), 1e-12)

    def solve(rtol):
        return solve_ivp(lambda tt, xx: model.f(tt, xx, u), (0.0, t[-1]),
                         model.initial_state(), method='RK45', rtol=rtol, atol=rtol * scale,
                         t_eval=t)
    for rtol in RTOLS:
        e = _error(solve(rtol).y.T, reference)
        if e <= ACCURACY:
            seconds, _ = _best(lambda: solve(rtol))
            return seconds, rtol, e
    return None


def bench_offline(quick):
    """Compare ``simulate``'s stepping and ``loop --offline`` with solve_ivp."""
    from dynsim_ros.numerics.integrators import HOST_INTEGRATORS
    examples = EXAMPLES[2:3] if quick else EXAMPLES
    for plant, preset, spec, duration in examples:
        model = _model(plant, preset)
        inputs, u = _constant_input(model, spec)
        results = {}
        for name in (('rk4', 'zoh') if quick else tuple(HOST_INTEGRATORS)):
            found = _fixed_step(model, name, inputs, u, duration)
            if found is None:
                continue
            h, err, frames = found
            run = _open_loop(model, name, h, inputs)
            seconds, _ = _best(lambda: run(duration))
            results[name] = (seconds, h, err, frames)
        times = np.arange(int(round(duration / 0.01)) + 1) * 0.01
        if 'rk4' in results:
            _, h, _, frames = results['rk4']
            times = np.arange(frames + 1) * h
        reference = _reference(model, u, times)
        ivp = _solve_ivp_at(model, u, times, reference)
        ref = ivp[0] if ivp else None
        ivp_note = (f'solve_ivp RK45 rtol {ivp[1]:g} (error {ivp[2]:.1e}) on the same '
                    f'{len(times)} output times' if ivp else 'solve_ivp: no rtol reaches it')
        for label, name in (('rk4', 'rk4'), ('fastest method', None)):
            if name is None:
                name = min(results, key=lambda k: results[k][0]) if results else None
            if name not in results:
                row('offline', f'simulate {plant} {label}', 'n/a', ref,
                    note=f'no step up to {FRAMES[-1]} frames reaches {ACCURACY:g}')
                continue
            seconds, h, err, frames = results[name]
            row('offline', f'simulate {plant}, {label} ({name}, h={h:.3g} s) vs solve_ivp '
                f'at {ACCURACY:g} [CPU s]', seconds, ref,
                note=f'{duration:g} s simulated, error {err:.1e}, '
                f'{seconds / frames * 1e6:.2f} us/frame; {ivp_note}')
    # Per-frame cost of the case: table, rk4, exact, h = 0.001.
    model = _model('table', 'table_example_2_2.yaml')
    inputs, _ = _constant_input(model, 'force=const:53.37866')
    run = _open_loop(model, 'rk4', 0.001, inputs)
    cpu, _ = _best(lambda: run(10.0), 5)
    row('offline', 'open_loop.run, table, rk4, per frame [us]', cpu / 10_000 * 1e6, 26.0,
        note="reference: the issue's 26 us on main before; goal ratio <= 0.333")
    bench_loop_offline(quick)


def bench_loop_offline(quick):
    """``loop --offline`` per scenario against solve_ivp restarted each controller sample."""
    from dynsim_ros.loop import offline
    from dynsim_ros.loop.scenario import load_scenario
    from scipy.integrate import solve_ivp
    for name in SCENARIOS[1:2] if quick else SCENARIOS:
        scenario = load_scenario(name)
        cpu, trace = _best(lambda: offline.run(scenario), 3)
        sim = offline.plant_setup(scenario).simulation
        model = sim.model
        period = scenario.sample_time('controller')
        span = scenario.duration + scenario.step.time
        segments = int(round(span / period))
        u = np.zeros(len(model.input_names))
        x0 = np.asarray(model.initial_state(), dtype=float)
        rtol = 1e-9

        def replay():
            x = x0
            for i in range(segments):
                sol = solve_ivp(lambda tt, xx: model.f(tt, xx, u), (i * period,
                                (i + 1) * period), x, method='RK45', rtol=rtol,
                                atol=rtol * 1e-3)
                x = sol.y[:, -1]
            return x
        ref, _ = _best(replay, 1 if not quick else 1)
        row('offline', f'loop --offline {name} vs solve_ivp per control sample',
            cpu, ref, note=f'CPU s for {span:g} s; {segments} controller samples, '
            f'solve_ivp RK45 rtol {rtol:g} restarted at each')


# --------------------------------------------------------------- processes

def _env():
    """Return the environment for the node processes (the bench's own ROS domain)."""
    return dict(os.environ)


def _start(argv, log):
    """Start a process with its output in ``log``; return the Popen."""
    return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=_env(),
                            start_new_session=True)


def _stop(proc):
    """SIGINT, then wait (kill after 10 s); return the exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
    return proc.returncode


def _cpu_seconds(pid):
    """Return user + system CPU seconds of a process (and its threads)."""
    fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class _Diagnostics:
    """Collect the latest plant diagnostics of every node, in a background spin."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        import threading
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_monitor', context=self.context)
        self.latest = {}
        self._states = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        """Spin until shut down."""
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: B902 - shutdown races end the thread
            pass

    def watch_states(self, topics):
        """Subscribe the ``JointState`` of ``topics`` (replacing the ones before)."""
        from sensor_msgs.msg import JointState
        for sub in self._states:
            self.node.destroy_subscription(sub)
        self._states = [self.node.create_subscription(JointState, t, lambda m: None, 10)
                        for t in topics]

    def _on(self, msg):
        """Keep each status's values by status name."""
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'slips' in values:
                self.latest[status.name] = values

    def reset(self):
        """Forget what was received."""
        self.latest = {}

    def total(self, key):
        """Return the sum of ``key`` over the nodes heard from, and their number."""
        total = 0.0
        for values in self.latest.values():
            try:
                total += float(values.get(key, 'nan'))
            except ValueError:
                total = math.nan
        return total, len(self.latest)

    def close(self):
        """Shut the monitor down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)
        self._thread.join(2)


def _plant_argv(step, publish_every=1, namespace=None, extra=()):
    """Return the argv of a table plant at ``step``."""
    argv = [str(LIB / 'table_plant'), '--ros-args', '-p', f'step_size:={step}',
            '-p', f'publish_every:={publish_every}', '-p', 'diagnostics_period:=0.5',
            '-p', f'max_catch_up_frames:={max(10, int(0.1 / step))}']
    if namespace:
        argv += ['-r', f'__ns:={namespace}']
    return argv + list(extra)


#: Start-up time excluded from every measurement [s] (shorter with --quick).
WARMUP = {'quick': 2.0, 'full': 3.0}
MODE = ['full']


def _measure(argvs, seconds, diag, warmup=None):
    """
    Run the processes; return ``(CPU s per process per s, slips, nodes heard, ok)``.

    CPU is measured over ``seconds`` after ``warmup`` (start-up excluded);
    slips are the nodes' own counts from their last diagnostics.
    """
    warmup = WARMUP[MODE[0]] if warmup is None else warmup
    with tempfile.TemporaryDirectory() as tmp:
        logs = [open(pathlib.Path(tmp) / f'{i}.log', 'w') for i in range(len(argvs))]
        procs = [_start(a, log) for a, log in zip(argvs, logs)]
        try:
            time.sleep(warmup)
            diag.reset()
            before = [_cpu_seconds(p.pid) for p in procs]
            # The slip count at the start: the diagnostics after the warm-up.
            settle = 0.6
            time.sleep(settle)
            start_slips = diag.total('slips')[0]
            t0 = time.monotonic()
            time.sleep(seconds)
            used = [_cpu_seconds(p.pid) - b for p, b in zip(procs, before)]
            wall = time.monotonic() - t0 + settle
            time.sleep(0.6)
            slips, heard = diag.total('slips')
        finally:
            status = [_stop(p) for p in procs]
            for log in logs:
                log.close()
    ok = all(s == 0 for s in status)
    return float(np.mean(used)) / wall, slips - (start_slips or 0.0), heard, ok


def bench_cpu(quick, diag):
    """Plant node CPU per frame against a bare rclpy timer, 100 Hz and 1 kHz."""
    seconds = 3.0 if quick else 15.0
    for rate in (100, 1000):
        step = 1.0 / rate
        plant_cpu, slips, heard, ok = _measure([_plant_argv(step)], seconds, diag)
        bare_cpu, _, _, _ = _measure([[sys.executable, __file__, '_bare_timer', str(rate)]],
                                     seconds, diag)
        row('cpu', f'table_plant CPU per frame at {rate} Hz [us]', plant_cpu / rate * 1e6,
            bare_cpu / rate * 1e6, note=f'bare rclpy timer, same 4 messages; plant '
            f'{plant_cpu * 100:.1f} % of a core, {int(slips)} slips' + ('' if ok else
                                                                       '; exit != 0'))


def bench_substeps(quick, diag):
    """The sub-stepping goal: 10 kHz physics with 1 kHz frames, 0 slips."""
    seconds = 3.0 if quick else 30.0
    cpu, slips, heard, ok = _measure(
        [_plant_argv(0.001, extra=['-p', 'substeps:=10'])], seconds, diag)
    plain, _, _, _ = _measure([_plant_argv(0.001)], seconds, diag)
    row('rate', f'1 kHz frames x substeps 10 (10 kHz physics), slips over {seconds:g} s',
        float(slips) if heard else 'n/a', None,
        note=f'{cpu * 100:.0f} % of a core (substeps 1: {plain * 100:.0f} %); goal 0 slips: '
        + ('met' if heard and slips == 0 and ok else 'not met'))


def bench_rate(quick, diag):
    """Highest frame rate with 0 slips, with publish_every 1 and 10."""
    seconds = 3.0 if quick else 30.0
    ladder = (1000, 2000) if quick else (1000, 2000, 3000, 4000, 5000, 7000, 10000)
    for every in (1, 10):
        best, last = None, None
        for rate in ladder:
            cpu, slips, heard, ok = _measure([_plant_argv(1.0 / rate, every)], seconds, diag)
            last = (rate, slips, cpu)
            if heard == 0 or slips != 0 or not ok:
                break
            best = (rate, cpu)
        note = (f'next rung {last[0]} Hz: {int(last[1]) if last[1] == last[1] else "?"} '
                'slips' if best is None or best[0] != last[0] else 'top of the ladder')
        row('rate', f'highest rate, 0 slips over {seconds:g} s, publish_every {every} [Hz]',
            float(best[0]) if best else 'none', None,
            note=(f'{best[1] * 100:.0f} % of a core; ' if best else '') + note)


def bench_latency(quick):
    """Loop latency per hop of each scenario against raw ping-pong."""
    pong = _start([sys.executable, __file__, '_pong'], subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, __file__, '_ping', '5' if quick else '20'],
                             capture_output=True, text=True, env=_env(), timeout=120)
        one_way = [float(v) for v in out.stdout.split()] if out.returncode == 0 else []
    finally:
        _stop(pong)
    raw = float(np.median(one_way)) if one_way else None
    raw95 = float(np.percentile(one_way, 95)) if one_way else None
    row('latency', 'raw rclpy one-way hop, median / p95 [ms]',
        f'{raw * 1e3:.3f} / {raw95 * 1e3:.3f}' if raw else 'n/a', None,
        note='ping-pong between two processes, 100 Hz, round trip / 2')
    try:
        from dynsim_ros.loop.online import runner as online
        from dynsim_ros.loop.scenario import load_scenario
    except ImportError as err:
        row('latency', 'loop hops', 'n/a', None, note=str(err))
        return
    with tempfile.TemporaryDirectory() as tmp:
        event = pathlib.Path(tmp) / 'event.yaml'
        for trigger in ('timer', 'event'):
            for name in SCENARIOS[1:2] if quick else SCENARIOS:
                event.write_text(f'/{name}/sensor:\n  ros__parameters:\n    trigger: event\n'
                                 f'/{name}/controller:\n  ros__parameters:\n'
                                 '    trigger: event\n')
                files = [str(event)] if trigger == 'event' else []
                try:
                    scenario = load_scenario(name, params_files=files)
                    _, health = online.run(scenario)
                except Exception as err:  # noqa: B902 - report a failed scenario, go on
                    row('latency', f'{name} ({trigger})', 'n/a', None,
                        note=f'{type(err).__name__}: {err}')
                    continue
                _latency_rows(name, trigger, health, raw, scenario.step_size,
                              health.window.get('slips', 0))


def _latency_rows(name, trigger, health, raw, frame, slips):
    """Add the hops of one online run."""
    latency = getattr(health, 'latency', {}) or {}
    for hop in ('plant_sensor', 'sensor_command', 'command_plant', 'loop'):
        values = latency.get(hop) or []
        if not values:
            continue
        median = float(np.median(values))
        p95 = float(np.percentile(values, 95))
        note = 'ratio: median vs raw one-way hop median'
        if hop == 'loop' and trigger == 'event':
            note += (f'; goal p95 <= frame + 2 ms = {(frame + 0.002) * 1e3:.1f} ms: '
                     + ('met' if p95 <= frame + 0.002 else 'not met'))
        row('latency', f'{name} ({trigger}) {hop.replace("_", " -> ")} median / p95 [ms]',
            f'{median * 1e3:.2f} / {p95 * 1e3:.2f}', f'{raw * 1e3:.3f}' if raw else None,
            ratio=median / raw if raw else None,
            note=note + (f'; {slips} plant slips in the window' if slips else ''))


def bench_plants(quick, diag):
    """Plants at 100 Hz with 0 slips, one per process and many per process."""
    seconds = 3.0 if quick else 30.0
    counts = (4,) if quick else (8, 16, 24, 32)
    best = None
    for n in counts:
        argvs = [_plant_argv(0.01, namespace=f'/bench{i}') for i in range(n)]
        cpu, slips, heard, ok = _measure(argvs, seconds, diag,
                                         warmup=WARMUP[MODE[0]] + 0.3 * n)
        if heard < n or slips != 0 or not ok:
            row('plants', f'{n} plant processes at 100 Hz', 'slipped', None,
                note=f'{int(slips) if slips == slips else "?"} slips, {heard} heard; '
                f'{cpu * 100:.1f} % of a core each')
            break
        best = (n, cpu)
    if best:
        n, cpu = best
        row('plants', 'plants per core at 100 Hz, one per process', 1.0 / cpu, None,
            note=f'{n} ran with 0 slips over {seconds:g} s; {cpu * 100:.1f} % of a core each')
    bench_hosts(quick, diag)


def bench_hosts(quick, diag):
    """Tank plants at 100 Hz with 0 slips, many in one ``plant_host``."""
    seconds = 3.0 if quick else 30.0
    host = LIB / 'plant_host'
    if not host.exists():
        row('plants', 'plants per core at 100 Hz, many per process', 'n/a', None,
            note='no plant_host executable yet')
        return
    best = None
    for n in ((40, 80) if quick else (40, 60, 80, 100)):
        # Tank plants; each one's state and the diagnostics subscribed, value topics not.
        argv = [str(host)] + [f'tank:/host{i}' for i in range(n)] + [
            '--ros-args', '-p', 'diagnostics_period:=0.5']
        diag.watch_states([f'/host{i}/state' for i in range(n)])
        try:
            cpu, slips, heard, ok = _measure([argv], seconds, diag,
                                             warmup=WARMUP[MODE[0]] + 0.05 * n)
        finally:
            diag.watch_states([])
        if heard < n or slips != 0 or not ok:
            row('plants', f'{n} plants in one plant_host at 100 Hz', 'slipped', None,
                note=f'{int(slips) if slips == slips else "?"} slips, {heard} heard; '
                f'{cpu * 100:.0f} % of a core ({n / cpu:.0f} plants per core at that cost)')
            break
        best = (n, cpu)
    if best:
        n, cpu = best
        row('plants', 'tank plants per core at 100 Hz, many per process', n / cpu, 80.0,
            note=f'{n} in one plant_host with 0 slips, state and diagnostics subscribed; '
            f'{cpu * 100:.0f} % of a core; goal 80')


def bench_clock(quick):
    """Lockstep real-time factor per scenario, from scripts/bench_clock.py if present."""
    script = HERE / 'bench_clock.py'
    if not script.exists():
        row('clock', 'lockstep real-time factor', 'n/a: no clock yet', None)
        return
    # Short runs with --quick when the script takes these options; else its defaults.
    short = ['--duration', '2', '--paced-seconds', '2'] if quick else []
    out = subprocess.run([sys.executable, str(script)] + short,
                         capture_output=True, text=True, env=_env(), timeout=900)
    if short and out.returncode == 2:
        out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                             env=_env(), timeout=900)
    for line in out.stdout.strip().splitlines() or ['(no output)']:
        row('clock', 'bench_clock.py', line.strip(), None,
            note='' if out.returncode == 0 else f'exit {out.returncode}')


# ---------------------------------------------------------- reference nodes

def _bare_timer(rate):
    """A bare rclpy timer publishing the table plant's four messages at ``rate``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('bare_timer')
    state = node.create_publisher(JointState, 'state', 1000)
    values = [node.create_publisher(Float64, n, 1000)
              for n in ('position', 'velocity', 'acceleration')]
    clock = node.get_clock()

    def tick():
        msg = JointState()
        msg.header.stamp = clock.now().to_msg()
        msg.name = ['position', 'velocity']
        msg.position = [0.0, 0.0]
        msg.velocity = [0.0, 0.0]
        state.publish(msg)
        for pub in values:
            pub.publish(Float64(data=0.0))
    node.create_timer(1.0 / rate, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def _pong():
    """Echo ``bench_ping`` on ``bench_pong``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('bench_pong')
    pub = node.create_publisher(Float64, 'bench_pong', 10)
    node.create_subscription(Float64, 'bench_ping', pub.publish, 10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def _ping(seconds):
    """Ping at 100 Hz for ``seconds``; print one-way times (round trip / 2) [s]."""
    import rclpy
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('bench_ping')
    pub = node.create_publisher(Float64, 'bench_ping', 10)
    times = []
    node.create_subscription(
        Float64, 'bench_pong', lambda msg: times.append((time.perf_counter() - msg.data) / 2),
        10)
    deadline = time.monotonic() + 10.0
    while node.count_subscribers('bench_ping') == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.create_timer(0.01, lambda: pub.publish(Float64(data=time.perf_counter())))
    end = time.monotonic() + 1.0 + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    print(' '.join(f'{t:.9f}' for t in times[100:]))
    return 0


SECTIONS = ('offline', 'cpu', 'rate', 'latency', 'plants', 'hosts', 'clock')


def _section_rows(tree, section, quick):
    """
    Run one section with checkout ``tree``'s nodes, package and bench script; return its rows.

    Each checkout measures with its own ``scripts/bench.py`` (the module paths of the
    package may differ between them); the rows are matched by their measure's name.
    """
    tree = pathlib.Path(tree).resolve()
    lib = tree / 'install' / 'dynsim_ros' / 'lib' / 'dynsim_ros'
    cmd = (f'source {tree}/scripts/env.sh >/dev/null && exec python {tree / "scripts" / "bench.py"} '
           f'--only {section} --lib {lib}' + (' --quick' if quick else ''))
    out = subprocess.run(['bash', '-c', cmd], capture_output=True, text=True,
                         env=dict(os.environ))
    got = []
    for line in out.stdout.splitlines():
        cells = [c.strip() for c in line.strip().split(' | ')]
        if line.startswith('  ') and len(cells) == 6 and cells[0] in SECTIONS:
            got.append(cells)
    return got


def compare(base, only, quick):
    """Run the sections for ``base`` and this checkout alternately; print both, and ratios."""
    trees = {'before': pathlib.Path(base).resolve(), 'after': ROOT}
    sections = [s.strip() for s in only.split(',') if s.strip()]
    print(f'# side by side: before = {trees["before"]}, after = {ROOT}')
    print(f'load average at start: {" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    started = time.monotonic()
    table = []
    for k, section in enumerate(sections):
        order = ('before', 'after') if k % 2 == 0 else ('after', 'before')
        got = {name: _section_rows(trees[name], section, quick) for name in order}
        before = {cells[1]: cells for cells in got['before']}
        after = {cells[1]: cells for cells in got['after']}
        blank = ('',) * 6
        for what in list(before) + [w for w in after if w not in before]:
            b, a = before.get(what, blank), after.get(what, blank)
            try:
                ratio = _fmt(float(a[3]) / float(b[3]))
            except ValueError:
                ratio = ''
            note = a[5] if a[5] == b[5] or not b[5] else f'before: {b[5]}; after: {a[5]}'
            table.append((section, what, b[2], b[3], a[2], a[3], ratio, note))
            print('  ' + ' | '.join(table[-1]), flush=True)
    _table(('section', 'measure', 'ratio before', 'before', 'ratio after', 'after',
            'after / before', 'notes'), table, started)
    return 0


def _table(header, cells_of_rows, started):
    """Print the result table in Markdown, then the load and the run's wall time."""
    print()
    print('| ' + ' | '.join(header) + ' |')
    print('|' + '---|' * len(header))
    for cells in cells_of_rows:
        print('| ' + ' | '.join(c.replace('|', '/') for c in cells) + ' |')
    print(f'\nload average at end: {" ".join(f"{v:.2f}" for v in os.getloadavg())}; '
          f'took {time.monotonic() - started:.0f} s')


def main(argv=None):
    """Run the benchmarks; print the table."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '_bare_timer':
        return _bare_timer(float(argv[1]))
    if argv and argv[0] == '_pong':
        return _pong()
    if argv and argv[0] == '_ping':
        return _ping(float(argv[1]))
    parser = argparse.ArgumentParser(prog='bench.sh', description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='short runs (under 2 minutes)')
    parser.add_argument('--only', default=','.join(SECTIONS),
                        help='comma-separated sections: ' + ', '.join(SECTIONS))
    parser.add_argument('--compare', metavar='DIR',
                        help='another checkout (built the same way): run each section for it '
                        'and for this one, alternating, and print both and their ratio')
    parser.add_argument('--lib', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.lib:
        global LIB
        LIB = pathlib.Path(args.lib)
    if args.compare:
        return compare(args.compare, args.only, args.quick)
    only = [s.strip() for s in args.only.split(',') if s.strip()]
    MODE[0] = 'quick' if args.quick else 'full'
    unknown = [s for s in only if s not in SECTIONS]
    if unknown:
        parser.error(f"unknown section '{unknown[0]}'; sections: {', '.join(SECTIONS)}")
    started = time.monotonic()
    cpu = next((line.split(':', 1)[1].strip() for line in
                pathlib.Path('/proc/cpuinfo').read_text().splitlines()
                if line.startswith('model name')), platform.processor())
    print(f'# dynsim_ros benchmarks ({"quick" if args.quick else "full"})')
    print(f'machine: {cpu}, {os.cpu_count()} cores, {platform.system()} '
          f'{platform.release()}; Python {platform.python_version()}; '
          f'RMW {os.environ.get("RMW_IMPLEMENTATION", "default (Fast DDS)")}; '
          f'ROS_DOMAIN_ID {os.environ.get("ROS_DOMAIN_ID", "0")}')
    print(f'load average at start: {" ".join(f"{v:.2f}" for v in os.getloadavg())} '
          '(other work on the machine makes the figures noisy)')
    print(f'command: scripts/bench.sh {" ".join(argv)}'.rstrip())
    print(flush=True)
    diag = _Diagnostics() if {'cpu', 'rate', 'plants', 'hosts'} & set(only) else None
    try:
        if 'offline' in only:
            bench_offline(args.quick)
        if 'cpu' in only:
            bench_cpu(args.quick, diag)
        if 'rate' in only:
            bench_rate(args.quick, diag)
            bench_substeps(args.quick, diag)
        if 'latency' in only:
            bench_latency(args.quick)
        if 'plants' in only:
            bench_plants(args.quick, diag)
        elif 'hosts' in only:
            bench_hosts(args.quick, diag)
        if 'clock' in only:
            bench_clock(args.quick)
    finally:
        if diag is not None:
            diag.close()
    _table(('section', 'measure', 'ratio', 'dynsim_ros', 'reference', 'notes'), rows,
           started)
    return 0


if __name__ == '__main__':
    sys.exit(main())
