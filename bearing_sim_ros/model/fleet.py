"""A fleet of bearings advanced by one kernel call (ROS-free).

>>> fleet = FleetSimulator({"de": SimConfig(), "fe": SimConfig({"load_n": 900.0})})
>>> out = fleet.advance(1000)          # {"de": (1000,) m/s^2, "fe": (1000,) m/s^2}
>>> fleet.update("fe", {"speed_rpm": 1200.0})

Each bearing is a :class:`~bearing_sim_ros.model.simulator.BearingSimulator` (its own configuration, static
equilibrium, settling, anti-alias FIR, noise generator and state). :meth:`FleetSimulator.advance` advances all
of them by the same number of output samples in ONE call of :func:`advance_all`, a numba function (``nogil``:
the GIL is released for the whole chunk, so a ROS executor keeps serving while the fleet computes) that loops
over the bearings and calls the kernel's own integrators (:func:`kernel.integrate` for ``solver.scheme`` rk4,
:func:`kernel.integrate_exp` for the exponential schemes) on each bearing's arrays, in place. The per-sample
arithmetic is therefore the same compiled code on the same inputs as :meth:`BearingSimulator.advance`: each
bearing's output is bit-identical to that bearing simulated alone (``test/test_fleet_model.py``), with one
exception: the slip effect's jitter (``effects.slip.enabled``) draws from numba's one per-thread generator,
which the bearings of a fleet share, so with slip on a bearing's jitter sequence depends on the others; it is
reproducible for the same fleet when the thread that advances it was seeded by :meth:`FleetSimulator.seed_thread`
(the constructor seeds its own thread).

Sample rates must be equal (one stream clock); everything else may differ per bearing, including the number
of balls (bearing preset) and the scheme.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numba.typed import List

from . import kernel as K
from .config import ConfigError, SimConfig
from .simulator import BearingSimulator, CheckedUpdate

# The drivers live in kernel.py: numba's cache checks only the defining file, so a driver cached here would keep
# an old copy of the integrators after an edit of kernel.py.
SCHEME_RK4 = K.SCHEME_RK4
SCHEME_EXP = K.SCHEME_EXP
advance_all = K.advance_all
advance_all_parallel = K.advance_all_parallel


class FleetSimulator:
    """N bearings, each a :class:`BearingSimulator`, advanced together by :func:`advance_all`.

    ``configs``: bearing name -> configuration (:class:`SimConfig` or a mapping of parameter values); the
    order is kept. ``parallel``: advance the bearings on numba's threads (:func:`advance_all_parallel`, one
    per core by default) instead of one after the other in the calling thread; the outputs are the same.
    Raises :class:`ConfigError` naming the bearing when a configuration is invalid or the sample rates
    differ."""

    def __init__(self, configs: Mapping[str, SimConfig | Mapping[str, Any]], parallel: bool = False):
        if not configs:
            raise ConfigError("fleet: no bearings")
        self.names: list[str] = list(configs)
        self.sims: dict[str, BearingSimulator] = {}
        for name, config in configs.items():
            try:
                cfg = config if isinstance(config, SimConfig) else SimConfig(config)
                self.sims[name] = BearingSimulator(cfg)
            except ConfigError as exc:
                raise ConfigError(f"{name}: {exc}") from None
        rates = {float(s.sample_rate_hz) for s in self.sims.values()}
        if len(rates) != 1:
            raise ConfigError(
                "fleet: every bearing needs the same sample_rate_hz; got "
                + ", ".join(f"{n} {s.sample_rate_hz:g} Hz" for n, s in self.sims.items())
            )
        self.sample_rate_hz = rates.pop()
        self._lists: tuple | None = None
        self._n_out = -1
        self._advance = advance_all_parallel if parallel else advance_all
        self.parallel = bool(parallel)
        self.seed_thread()
        self.advance(0)  # compiles (or loads from numba's cache) advance_all now, not in the first chunk

    def seed_thread(self) -> None:
        """Seed numba's generator of the calling thread (the slip effect's jitter) with the first bearing's
        ``seed``: call it in the thread that will advance the fleet, before the first chunk."""
        K.seed_kernel_rng(int(self.sims[self.names[0]].config["seed"]))

    # ------------------------------------------------------------------ kernel arguments
    def _build(self, n_out: int) -> tuple:
        """The typed lists :func:`advance_all` takes: references to each simulator's own arrays (the kernel
        works on them in place), plus one output buffer of ``n_out`` samples per bearing."""
        sims = [self.sims[n] for n in self.names]
        max_nb = max(s.n_balls for s in sims)

        def typed(arrays: list) -> List:
            out = List()
            for a in arrays:
                out.append(a)
            return out

        arrays = [s.kernel_arrays() for s in sims]
        placeholder = np.zeros(_coef_shape(sims))
        return (
            typed([a.y for a in arrays]),
            typed([a.phase for a in arrays]),
            np.array([s.steps_per_sample for s in sims], dtype=np.int64),
            np.array([s.step_s for s in sims], dtype=np.float64),
            typed([a.p for a in arrays]),
            np.array([s.n_balls for s in sims], dtype=np.int64),
            typed([a.th_base for a in arrays]),
            typed([a.last_rev for a in arrays]),
            typed([a.fir for a in arrays]),
            typed([a.fir_buf for a in arrays]),
            typed([a.istate for a in arrays]),
            typed([np.empty(n_out) for _ in sims]),
            np.array([SCHEME_RK4 if a.coef is None else SCHEME_EXP for a in arrays], dtype=np.int64),
            typed([placeholder if a.coef is None else a.coef for a in arrays]),
            np.zeros((1, 4)),
            typed([np.zeros((1, 2 * max_nb)) for _ in sims]),
        )

    # ------------------------------------------------------------------ stepping
    def advance(self, n_samples: int) -> dict[str, np.ndarray]:
        """The next ``n_samples`` of every bearing's housing vertical acceleration (m/s^2, float64), by name.

        One :func:`advance_all` call for the whole fleet, then each bearing's gain and noise exactly as
        :meth:`BearingSimulator.advance` applies them. Raises ``SimulationDiverged`` (the first bearing that
        diverged, named) after all bearings were advanced."""
        n = int(n_samples)
        if n < 0:
            raise ValueError("advance: n_samples must be >= 0")
        if self._lists is None or n != self._n_out:
            self._lists = self._build(n)
            self._n_out = n
        (ys, phases, steps, hs, ps, nbs, th, revs, firs, bufs, ist, outs, schemes, coefs, rec_q, rec_fs) = self._lists
        status = np.zeros(len(self.names), dtype=np.int64)
        for s in self.sims.values():
            s.kernel_arrays().istate[K.I_REC_N] = 0  # no trace recorded
        self._advance(n, ys, phases, steps, hs, ps, nbs, th, revs, firs, bufs, ist, outs, schemes, coefs, rec_q, rec_fs,
                    status)  # fmt: skip
        result: dict[str, np.ndarray] = {}
        failure: Exception | None = None
        for i, name in enumerate(self.names):
            sim = self.sims[name]
            try:
                sim.account_steps(n, int(status[i]))
            except Exception as exc:  # noqa: BLE001 - reported after every bearing is accounted for
                if failure is None:
                    failure = type(exc)(f"{name}: {exc}")
            result[name] = sim.finish_output(outs[i])  # as BearingSimulator.advance: gain, chain, noise
        if failure is not None:
            raise failure
        return result

    # ------------------------------------------------------------------ run-time changes
    def check(
        self, name: str, changes: Mapping[str, Any], base: SimConfig | None = None, values_checked: bool = False
    ) -> CheckedUpdate:
        """Validate run-time ``changes`` of bearing ``name`` as a whole, without touching it
        (:meth:`BearingSimulator.check_update` on ``base``, default the bearing's configuration in use), for
        :meth:`apply`. Raises :class:`ConfigError` (the reason)."""
        try:
            return self.sims[name].check_update(changes, base, values_checked=values_checked)
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("(restart the simulator)", "(restart the fleet)")) from None

    def apply(self, name: str, checked: CheckedUpdate) -> None:
        """Install a change :meth:`check` accepted (no second validation), state and angles continuous."""
        self.sims[name].apply_update(checked)  # rewrites the parameter vector in place (the kernel's list holds it)
        self._lists = None  # the exponential schemes' coefficients are a new array after a change

    def update(self, name: str, changes: Mapping[str, Any]) -> None:
        """:meth:`check` then :meth:`apply`: nothing changes on error (:class:`ConfigError`)."""
        self.apply(name, self.check(name, changes))

    # ------------------------------------------------------------------ information
    @property
    def time_s(self) -> float:
        """Simulated time of the next output sample (s), the same for every bearing."""
        return self.sims[self.names[0]].time_s

    def diagnostics(self, name: str) -> dict[str, Any]:
        """The model summary of bearing ``name`` (:meth:`BearingSimulator.diagnostics`)."""
        return self.sims[name].diagnostics()


def _coef_shape(sims: list[BearingSimulator]) -> tuple[int, ...]:
    """The shape of an exponential scheme's coefficient table (a placeholder of it for rk4 bearings: the
    typed list needs one array type)."""
    for s in sims:
        coef = s.kernel_arrays().coef
        if coef is not None:
            return tuple(coef.shape)
    return (3, 1, 4)
