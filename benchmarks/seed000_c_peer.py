"""The seed 000 proposed closed loop in plain C, against wheelsim's ``simulate_tracking``.

Usage::

    python benchmarks/seed000_c_peer.py            # 10 s horizon, about 1 min
    python benchmarks/seed000_c_peer.py --quick    # 2 s horizon, fewer repeats: about 15 s
    python benchmarks/seed000_c_peer.py --rounds 3 # every measurement 3 times, interleaved; minima of all

The C peer (``benchmarks/c/seed000_proposed.c``) is the loop that
:func:`wheelsim.experiments.seed000_closed_loop.simulate_tracking` runs for the ``proposed`` case
of ``configs/seed000_comparison.yaml``: omni3 with force/torque pulses and eq. (7)'s switching
contact radius on RK4 at dt = 1 ms, the noisy 1 kHz pose sensor and 50 Hz target sensor, the
constant-velocity Kalman target filter as the reference, the GPI observer (p = 2) of the pose and
the compensated LQR law. It mirrors ``seed000_peers.naive_numpy`` equation by equation, with the
floating-point evaluation order of wheelsim's numba kernels.

This module builds it with the system C compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``) into
``benchmarks/c/build/`` (git-ignored), loads it with ctypes and exposes :func:`c_peer_run`. The
design numbers (the blocks' gains after ``reset``, the parameter matrix, the sampled target path)
come from the library, and the noise is drawn in Python from the generators wheelsim uses
(:func:`wheelsim.sim.run_generators`) and passed in, so the C trajectory can be compared with
wheelsim's (``tests/test_benchmark_c_peer.py``: bitwise equal here).

As a script it times the C loop (one thread) and wheelsim's ``simulate_tracking`` on the same loop
at B = 1 and B = 240, on the generated fused loop (the default path) and on the Python engine
(``path="python"``), with numba on one and two threads; it splits the fused call into the
generated function, the noise draws and the Python around them; it checks the issue's targets
(fused on one thread at most 2x the C loop at B = 1 and 1.5x at B = 240), prints tables and
writes ``benchmarks/results_seed000_c_peer.json``. Without a C compiler it says so and exits 0.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
C_SOURCE = HERE / "c" / "seed000_proposed.c"
BUILD_DIR = HERE / "c" / "build"  # ignored by the repository's .gitignore ("build/")
CONFIG = ROOT / "configs" / "seed000_comparison.yaml"
CASE = "proposed"
DEFAULT_OUTPUT = HERE / "results_seed000_c_peer.json"

#: Flags of every build. -ffp-contract=off: no fused multiply-add, so a * b + c rounds twice as in
#: numba's code (LLVM does not contract without fastmath); no -ffast-math for the same reason.
BASE_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-shared")
#: Tried first; dropped if the compiler rejects it. It only changes instruction selection.
OPTIONAL_FLAGS = ("-march=native",)
N_STATE = 9
MAX_OBS = 8  # benchmarks/c/seed000_proposed.c: order + 2 observer states per channel at most


class CCompilerNotFound(RuntimeError):
    """No C compiler on PATH (or $CC does not name one)."""


# ------------------------------------------------------------------------------------ build, load
def find_compiler() -> str | None:
    """Path of the C compiler to use: ``$CC`` if set (only it: a named compiler that is missing is
    not replaced by another), else the first of cc, gcc, clang on PATH; None if there is none."""
    env = os.environ.get("CC")
    for name in [env] if env else ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def _compiler_version(compiler: str) -> str:
    proc = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False)
    return (proc.stdout or proc.stderr).strip().splitlines()[0] if (proc.stdout or proc.stderr) else "unknown"


def _compile(compiler: str, flags: tuple[str, ...], target: Path) -> subprocess.CompletedProcess:
    """Compile to a temporary file next to ``target`` and rename it into place (safe when two
    processes build at once)."""
    fd, tmp = tempfile.mkstemp(prefix=target.stem + ".", suffix=".so.tmp", dir=str(target.parent))
    os.close(fd)
    cmd = [compiler, *flags, "-o", tmp, str(C_SOURCE), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    proc.args = cmd
    if proc.returncode == 0:
        os.replace(tmp, target)
    elif os.path.exists(tmp):
        os.unlink(tmp)
    return proc


@functools.lru_cache(maxsize=None)
def build_library() -> dict:
    """Build (once per source, compiler and flags) and return {"path", "compiler", "version", "flags", "command"}.

    The library's name holds a hash of the source, the compiler's version line and the flags, so
    a changed source or compiler builds anew and a build is never reused for another.
    """
    compiler = find_compiler()
    if compiler is None:
        raise CCompilerNotFound("no C compiler found ($CC, or cc/gcc/clang on PATH): the C peer cannot be built")
    version = _compiler_version(compiler)
    source = C_SOURCE.read_bytes()
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    errors = []
    for flags in (BASE_FLAGS + OPTIONAL_FLAGS, BASE_FLAGS):
        key = hashlib.sha256(b"\0".join([source, compiler.encode(), version.encode(), " ".join(flags).encode(),
                                         platform.machine().encode()])).hexdigest()[:16]
        target = BUILD_DIR / f"seed000_proposed-{key}.so"
        command = " ".join([compiler, *flags, "-o", str(target), str(C_SOURCE), "-lm"])
        if target.exists():
            return {"path": str(target), "compiler": compiler, "version": version, "flags": list(flags), "command": command}
        proc = _compile(compiler, flags, target)
        if proc.returncode == 0:
            return {"path": str(target), "compiler": compiler, "version": version, "flags": list(flags), "command": command}
        errors.append(f"$ {' '.join(proc.args)}\n{proc.stderr}")
    raise RuntimeError("building the C peer failed:\n" + "\n".join(errors))


@functools.lru_cache(maxsize=None)
def load_library():
    """The ctypes handle of ``run_loop`` (argument types declared, arrays checked by numpy)."""
    info = build_library()
    lib = ctypes.CDLL(info["path"])
    f64 = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    f64w = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS, WRITEABLE")
    i64w = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS, WRITEABLE")
    c_int, c_double = ctypes.c_int, ctypes.c_double
    fn = lib.run_loop
    fn.restype = c_int
    fn.argtypes = [
        c_int, c_int, c_double, c_int, c_int,  # B, n_steps, dt, record_every, n_rec
        f64, f64, c_int, f64,  # x0, params, n_params, bound
        c_int, f64, f64, c_int,  # pose_every, pose_std, pose_noise, n_pose
        c_int, f64, f64, c_double, c_int,  # tgt_every, tgt_pos, tgt_noise, tgt_std, n_tgt
        c_int, c_double, c_double,  # ctrl_every, ctrl_period, heading
        c_int, f64, f64, f64,  # kf_every, kf_q, kf_r, kf_p0
        c_int, f64, f64, f64,  # n_obs, phi, gamma, eso_gain
        f64, f64, f64, f64,  # input_gain, kp, kd, limit
        f64w, f64w, f64w, i64w,  # state_rec, ref_rec, volt_rec, fail
    ]
    return fn


# ------------------------------------------------------------------------------------------- run
@dataclass
class CPeerRun:
    """What the C loop records: time (T,), state (B, T, 9), reference and voltage (B, T, 3)."""

    time: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    voltage: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return getattr(self, name)


def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


class CPeerLoop:
    """Everything the C loop needs for one batch, prepared once; :meth:`run` calls C (and only C
    plus the allocation of the records), so timing it times the loop alone."""

    def __init__(self, robot, settings, setup, run_indices=None, seed: int = 0) -> None:
        from wheelsim.experiments.seed000_closed_loop import build_blocks
        from wheelsim.models.omni3 import Omni3EventPlant
        from wheelsim.sim import run_generators, steps_of

        if settings.kind != "observer" or settings.observer_input != "pose":
            raise NotImplementedError("the C peer covers the observer on the pose (case proposed) only")
        if setup.reference_mode != "filtered":
            raise NotImplementedError("the C peer covers the filtered reference only")
        if run_indices is None:
            sizes = {s for s in (robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
            if len(sizes) > 1:
                raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
            run_indices = range(sizes.pop() if sizes else 1)
        run_indices = [int(r) for r in run_indices]
        B = len(run_indices)
        # ------------------------------------------------- design numbers from the library's blocks
        plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
        blocks = build_blocks(setup, settings)
        for bl in blocks:
            bl.reset(B, run_generators(seed, run_indices, bl.name))
        pose_b, tgt_b, ref_b, obs_b, ctl_b = blocks
        dt = float(setup.dt)
        n_steps = steps_of(setup.duration, dt, "duration")
        every = steps_of(setup.record_period, dt, "record_period")
        pose_every, tgt_every, ref_every, obs_every, ctl_every = (steps_of(bl.period, dt, bl.name) for bl in blocks)
        if not ref_every == obs_every == ctl_every:
            raise ValueError("the C peer runs the target filter, observer and controller at one period")
        if any(getattr(bl, "latency", 0.0) != 0.0 for bl in blocks):
            raise NotImplementedError("the C peer has no block latency")
        d = _design_numbers(ref_b, obs_b, ctl_b)
        if not np.array_equal(d["input_gain"], d["controller_gain"]):
            raise ValueError("observer and controller must use the same input gain")
        n_obs = d["phi"].shape[0]
        if not 3 <= n_obs <= MAX_OBS:
            raise ValueError(f"observer order {settings.order} outside what the C peer takes (n_obs <= {MAX_OBS})")
        n_pose = n_steps // pose_every + 1
        n_tgt = n_steps // tgt_every + 1
        self.batch, self.n_steps, self.dt, self.every = B, n_steps, dt, every
        self.n_rec = n_steps // every + 1
        self.x0 = _c(plant.initial_state(B))
        self.params = _c(plant.event_parameter_matrix(B))
        self.bound = _c(np.broadcast_to(np.asarray(setup.divergence_bound, dtype=float), (N_STATE,)))
        self.pose_every, self.tgt_every, self.ctrl_every = pose_every, tgt_every, ref_every
        self.pose_std = _c(pose_b.std)
        self.tgt_std = float(tgt_b.std)
        # ------------------------------------------- noise: the sensors' own streams, drawn up front
        # A Generator yields the same standard normals drawn in chunks (as the sensors do) or at once.
        self.pose_noise = np.stack([g.standard_normal((n_pose, 3)) for g in run_generators(seed, run_indices, pose_b.name)])
        self.tgt_noise = np.stack([g.standard_normal((n_tgt, 2)) for g in run_generators(seed, run_indices, tgt_b.name)])
        self.tgt_pos = _c(setup.target.position(np.arange(n_tgt) * tgt_every * dt))
        self.ctrl_period = float(setup.control_period)
        self.heading = float(setup.heading_reference)
        self.kf_every = int(d["kf_every"])
        self.kf_q, self.kf_r, self.kf_p0 = _c(d["kf_q"]), _c(d["kf_r"]), _c(d["kf_p0"])
        self.n_obs = int(n_obs)
        self.phi, self.gamma, self.eso_gain = _c(d["phi"]), _c(d["gamma"]), _c(d["eso_gain"])
        self.input_gain = _c(d["input_gain"])
        self.kp, self.kd, self.limit = _c(d["kp"]), _c(d["kd"]), _c(d["limit"])
        self.time = np.arange(self.n_rec) * (every * dt)
        self._fn = load_library()

    def run(self) -> CPeerRun:
        from wheelsim.errors import SimulationDiverged

        B, n_rec = self.batch, self.n_rec
        state = np.full((B, n_rec, N_STATE), np.nan)
        ref = np.full((B, n_rec, 3), np.nan)
        volt = np.full((B, n_rec, 3), np.nan)
        fail = np.full(B, -1, dtype=np.int64)
        code = self._fn(
            B, self.n_steps, self.dt, self.every, n_rec,
            self.x0, self.params, self.params.shape[1], self.bound,
            self.pose_every, self.pose_std, self.pose_noise, self.pose_noise.shape[1],
            self.tgt_every, self.tgt_pos, self.tgt_noise, self.tgt_std, self.tgt_noise.shape[1],
            self.ctrl_every, self.ctrl_period, self.heading,
            self.kf_every, self.kf_q, self.kf_r, self.kf_p0,
            self.n_obs, self.phi, self.gamma, self.eso_gain,
            self.input_gain, self.kp, self.kd, self.limit,
            state, ref, volt, fail,
        )
        if code != 0:
            raise RuntimeError(f"run_loop rejected its arguments (code {code})")
        if (fail >= 0).any():
            failed = np.flatnonzero(fail >= 0)
            b = int(failed[np.argmin(fail[failed])])
            raise SimulationDiverged(time=float(fail[b] * self.dt), batch_index=b, variable="state",
                                     value=float("nan"), bound=float(self.bound[0]))
        return CPeerRun(self.time.copy(), state, ref, volt)


def _design_numbers(ref_b, obs_b, ctl_b) -> dict:
    """The gains the reset blocks hold (as ``seed000_peers.naive_numpy`` reads them): the target
    filter's Q, sigma_z^2, initial covariance and correction period; the observer's transition,
    gain and input gain; the law's K_p, K_d, limit and input gain."""
    try:
        kf = ref_b._kf
        return {
            "kf_every": kf.measurement_every, "kf_q": kf.filter._q, "kf_r": kf.filter._r,
            "kf_p0": kf.filter.covariance[:, :, [0, 2]],
            "phi": obs_b._phi, "gamma": obs_b._gamma, "eso_gain": obs_b._gain, "input_gain": obs_b._input_gain,
            "kp": ctl_b._kp, "kd": ctl_b._kd, "limit": ctl_b._lim, "controller_gain": ctl_b._gain,
        }
    except AttributeError as exc:  # the blocks are wheelsim's internals: say what to adapt
        raise RuntimeError(f"the C peer reads the reset blocks' design numbers and one has moved ({exc}); "
                           "adapt benchmarks/seed000_c_peer.py:_design_numbers") from exc


def c_peer_run(robot, settings, setup, run_indices=None, seed: int = 0) -> CPeerRun:
    """The C loop on the inputs of :func:`~wheelsim.experiments.seed000_closed_loop.simulate_tracking`
    (same robot, settings, setup, run indices and seed); its ``state`` is that of ``simulate_tracking``."""
    return CPeerLoop(robot, settings, setup, run_indices, seed).run()


def _built_simulator(robot, settings, setup):
    """The :class:`~wheelsim.sim.Simulator` ``simulate_tracking`` builds for these inputs, built once:
    timing its ``run`` times the fused loop with the engine's set-up around it (kernel set-ups, noise
    draws, records, the Result) but not the composition, validation and building of the loop."""
    from wheelsim.experiments.seed000_closed_loop import tracking_composition
    from wheelsim.scenario.runner import PerturbedComponent

    composition = tracking_composition(setup, settings, robot)
    return composition.simulator(plant=PerturbedComponent(composition.components[("plant",)], {}, robot))


def _rows(value) -> int | None:
    if value is None:
        return None
    arr = np.asarray(value)
    return int(arr.shape[0]) if arr.ndim == 2 else None


# ------------------------------------------------------------------------------------- benchmark
#: The issue's targets for the fused loop on ONE numba thread: at most this many times the C loop.
TARGET_RATIO = {1: 2.0, 240: 1.5}


def _load(duration: float):
    from wheelsim.scenario import load_scenario

    return load_scenario(str(CONFIG), [f"sim.duration={duration:g}"])


def _with_threads(threads: int, fn):
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return fn()
    finally:
        numba.set_num_threads(before)


class _Breakdown:
    """Where a ``simulate_tracking`` call spends its time: wraps (for the duration of a ``with``)
    ``Simulator.run``, the generated loop's ``FusedLoop.run`` (the numba function, with the thread
    pool that runs its chunks) and ``draw_normals`` (the noise, drawn up front), and sums them."""

    def __enter__(self):
        from wheelsim.sim import compiler, engine

        self.spent = {"simulator_run": 0.0, "fused_loop_run": 0.0, "draw_normals": 0.0}
        self._saved = [(engine.Simulator, "run", engine.Simulator.run), (compiler.FusedLoop, "run", compiler.FusedLoop.run),
                       (engine, "draw_normals", engine.draw_normals)]
        for (owner, attr, fn), key in zip(self._saved, self.spent):
            setattr(owner, attr, self._timed(fn, key))
        return self

    def _timed(self, fn, key):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.spent[key] += time.perf_counter() - start
        return wrapper

    def __exit__(self, *exc):
        for owner, attr, fn in self._saved:
            setattr(owner, attr, fn)
        return False


def _breakdown(call, repeats: int) -> dict:
    """Per-call means (s) of the parts of ``call`` (a fused ``simulate_tracking``), over ``repeats`` calls."""
    total = 0.0
    with _Breakdown() as b:
        for _ in range(repeats):
            start = time.perf_counter()
            call()
            total += time.perf_counter() - start
    sp = {k: v / repeats for k, v in b.spent.items()}
    total /= repeats
    return {
        "total_s": total,
        "fused_loop_run_s": sp["fused_loop_run"],  # the generated numba function (and its thread pool)
        "draw_normals_s": sp["draw_normals"],  # the sensors' noise, every tick drawn up front
        "simulator_setup_s": sp["simulator_run"] - sp["fused_loop_run"] - sp["draw_normals"],  # kernel_setup, tables, records, Result
        "simulate_tracking_rest_s": total - sp["simulator_run"],  # building plant and blocks, target and force series
    }


def main(argv: list[str] | None = None) -> int:
    import argparse
    import statistics

    sys.path.insert(0, str(HERE))
    from _common import git_state, table, timed_calls, versions, write_json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 s horizon instead of 10 s, fewer repeats")
    parser.add_argument("--rounds", type=int, default=1,
                        help="measure everything this many times, interleaved; each figure is the minimum of all "
                             "its calls (default: %(default)s)")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="JSON file (default: %(default)s)")
    args = parser.parse_args(argv)
    if find_compiler() is None:
        wanted = f"$CC = {os.environ['CC']!r}" if os.environ.get("CC") else "cc, gcc or clang"
        print(f"seed000_c_peer: no C compiler found ({wanted}); the C peer benchmark is SKIPPED (exit 0).")
        return 0
    started = time.perf_counter()
    load_start = os.getloadavg()
    info = build_library()
    print(f"C peer built with: {info['command']}\n  ({info['version']})", flush=True)

    import numba

    from wheelsim.experiments.seed000_closed_loop import simulate_tracking
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    quick = args.quick
    horizon = 2.0 if quick else 10.0
    scenario = _load(horizon)
    max_threads = numba.config.NUMBA_NUM_THREADS
    thread_counts = sorted({1, min(2, max_threads)})
    batches = (1, 240)

    def reps(kind, b):
        if kind == "python":
            return 1 if quick else (3 if b == 1 else 2)
        if b == 1:  # C and fused at B = 1 take milliseconds: many repeats
            return 5 if quick else 15
        return 2 if quick else (3 if kind == "c" else 5)

    # (path, batch, threads) -> {"all_s": [...], "loads": [...], "max_abs_state_difference_to_c": ...}
    samples: dict = {}
    inputs = {}
    sims = {}
    for b in batches:
        runs = list(range(b))
        robot, setup, settings = case_inputs(scenario, CASE, runs)
        loop = CPeerLoop(robot, settings, setup, runs)
        inputs[b] = (robot, setup, settings, runs, loop, loop.run())  # warm-up; the trajectory the others meet
        sims[b] = _built_simulator(robot, settings, setup)

    def record(key, timing, diff):
        entry = samples.setdefault(key, {"all_s": [], "cpu_s": [], "loads": [], "max_abs_state_difference_to_c": 0.0})
        entry["all_s"] += timing[0]
        entry["cpu_s"] += timing[1]
        entry["loads"].append(os.getloadavg()[0])
        entry["max_abs_state_difference_to_c"] = max(entry["max_abs_state_difference_to_c"], diff)

    timed = timed_calls

    breakdowns: dict = {}
    names = {"C run_loop": "C peer, run_loop only", "C with Python set-up": "C peer, with Python set-up (blocks, noise draws)",
             "fused": "simulate_tracking, fused (default)",
             "fused_sim": "fused loop: Simulator.run of the loop built once",
             "python": 'simulate_tracking, path="python"'}
    for rnd in range(args.rounds):
        for b in batches:
            robot, setup, settings, runs, loop, ref = inputs[b]
            print(f"round {rnd + 1}/{args.rounds}, B = {b}: C peer (load {os.getloadavg()[0]:.2f}) ...", flush=True)
            record(("C run_loop", b, 1), timed(loop.run, reps("c", b)), 0.0)
            record(("C with Python set-up", b, 1),
                   timed(functools.partial(c_peer_run, robot, settings, setup, runs), reps("c", b)), 0.0)
            for path in ("fused", "fused_sim", "python"):
                for threads in thread_counts:
                    print(f"round {rnd + 1}/{args.rounds}, B = {b}: {names[path]}, numba threads = "
                          f"{threads} (load {os.getloadavg()[0]:.2f}) ...", flush=True)

                    def call(path=path, robot=robot, settings=settings, setup=setup, runs=runs, sim=sims[b]):
                        if path == "fused_sim":
                            return sim.run(batch=len(runs), run_indices=runs)
                        return simulate_tracking(robot, settings, setup, runs, path=path)

                    out = _with_threads(threads, call)  # warm-up (compiles or loads the caches)
                    diff = float(np.max(np.abs(np.asarray(out["state"]) - ref.state)))
                    times = _with_threads(threads, lambda call=call: timed(call, reps(path, b)))
                    record((path, b, threads), times, diff)
                    if path == "fused":
                        bd = _with_threads(threads, lambda call=call: _breakdown(call, reps(path, b)))
                        breakdowns.setdefault((b, threads), []).append(bd)

    rows: list[dict] = []
    for (path, b, threads), e in samples.items():
        n = round(inputs[b][1].duration / inputs[b][1].dt)
        # the minimum: on a shared machine the other jobs only ever add time (the median is kept too)
        med = min(e["all_s"])
        rows.append({"path": names[path], "key": path, "batch": b, "threads": threads, "horizon_s": horizon,
                     "repeats": len(e["all_s"]), "wall_s": med, "wall_median_s": statistics.median(e["all_s"]), "all_s": e["all_s"], "load_average_1min": e["loads"],
                     "cpu_over_wall": statistics.median(c / w for c, w in zip(e["cpu_s"], e["all_s"])),
                     "us_per_run_step": med / (b * n) * 1e6,
                     "max_abs_state_difference_to_c": e["max_abs_state_difference_to_c"]})
    us = {(r["key"], r["batch"], r["threads"]): r["us_per_run_step"] for r in rows}
    for r in rows:
        r["ratio_to_c_run_loop"] = r["us_per_run_step"] / us[("C run_loop", r["batch"], 1)]
        r["ratio_to_c_with_setup"] = r["us_per_run_step"] / us[("C with Python set-up", r["batch"], 1)]
    table_rows = [[r["path"], str(r["batch"]), str(r["threads"]), f"{r['horizon_s']:g} s", f"{r['wall_s']:.3g} s",
                   f"{r['us_per_run_step']:.3g}", f"{r['ratio_to_c_run_loop']:.3g}", f"{r['ratio_to_c_with_setup']:.3g}",
                   f"{r['max_abs_state_difference_to_c']:.1e}",
                   f"{min(r['load_average_1min']):.2f}-{max(r['load_average_1min']):.2f}", f"{r['cpu_over_wall']:.2f}"]
                  for r in rows]

    targets = []
    for key, what in (("fused_sim", "fused loop (Simulator.run)"), ("fused", "simulate_tracking")):
        for b, limit in TARGET_RATIO.items():
            ratio = us[(key, b, 1)] / us[("C run_loop", b, 1)]
            ratio_setup = us[(key, b, 1)] / us[("C with Python set-up", b, 1)]
            targets.append({"case": f"{what} on ONE thread / C run_loop, B = {b}", "key": key, "batch": b, "ratio": ratio,
                            "ratio_to_c_with_setup": ratio_setup, "target": limit, "met": ratio <= limit})
    target_rows = [[t["case"], f"{t['ratio']:.3g}", f"{t['ratio_to_c_with_setup']:.3g}", f"<= {t['target']:g}",
                    "yes" if t["met"] else "NO"] for t in targets]

    split = []
    for (b, threads), bds in breakdowns.items():
        n = round(inputs[b][1].duration / inputs[b][1].dt)
        med = {k: statistics.median(d[k] for d in bds) for k in bds[0]}
        split.append({"batch": b, "threads": threads, **med,
                      **{k.replace("_s", "_us_per_run_step"): v / (b * n) * 1e6 for k, v in med.items()}})
    split_rows = [[str(d["batch"]), str(d["threads"]), f"{d['total_s'] * 1e3:.3g} ms", f"{d['fused_loop_run_s'] * 1e3:.3g} ms",
                   f"{d['draw_normals_s'] * 1e3:.3g} ms", f"{d['simulator_setup_s'] * 1e3:.3g} ms",
                   f"{d['simulate_tracking_rest_s'] * 1e3:.3g} ms", f"{d['fused_loop_run_us_per_run_step']:.3g}"] for d in split]

    print()
    print(table(["path", "B", "threads", "horizon", "wall (minimum)", "us/run-step", "/ C run_loop", "/ C with set-up",
                 "max |state - C|", "load avg", "CPU / wall"], table_rows))
    print()
    print(table(["target (issue)", "ratio to C run_loop", "ratio to C with set-up", "target", "met?"], target_rows))
    print()
    print(table(["B", "threads", "simulate_tracking", "FusedLoop.run (numba)", "draw_normals", "Simulator set-up",
                 "simulate_tracking rest", "FusedLoop.run us/run-step"], split_rows))
    total = time.perf_counter() - started
    load_end = os.getloadavg()
    print(f"\n{'quick' if quick else 'full'} benchmark took {total:.1f} s; load average {load_start[0]:.2f} at the start, "
          f"{load_end[0]:.2f} at the end (1 min, {os.cpu_count()} CPUs); C flags: {' '.join(info['flags'])}; "
          f"results in {args.output}")
    write_json(args.output, {
        "mode": "quick" if quick else "full",
        "rounds": args.rounds,
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "load_average_start": list(load_start),
        "load_average_end": list(load_end),
        "versions": versions(),
        "git": git_state(ROOT),
        "compiler": info,
        "loop": f"seed 000 {CASE} case of {CONFIG.name}, {horizon:g} s at dt = 1 ms: omni3 + pulses + eq. (7) "
        "switching on RK4, pose and target sensors with noise, CV Kalman target filter, GPI observer (p = 2), "
        "compensated LQR law",
        "numba_threads_available": max_threads,
        "rows": rows,
        "targets": targets,
        "fused_breakdown": split,
        "total_s": total,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
