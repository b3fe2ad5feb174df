"""The wind-grain coupling loop, written once for every engine (it sees only the :class:`~aeolian.engines.Engine`
face).

Every ``coupling.every`` steps the engine calls :meth:`Coupler.__call__`, which applies to every mobile grain the
drag of Eq. S1, F = pi/(8 s) d^2 C_d(Re) |u_r| u_r, Re = |u_r| d / nu, with u_r = (u_x(z) - v_x, -v_y, -v_z) the
fluid-grain velocity difference at the grain centre (d = the grain's own diameter, u_x linear between the wind
grid's edges), and gives the fluid its side of it: per edge, the drag each edge's wind gave (the grain's
interpolation weights) and its slope on the wind.

Every ``coupling.wind_every`` steps the wind takes one implicit step of the Reynolds-averaged momentum balance of
the fluid, (1/s) du_x/dt = d tau_f/dz - f_x, with the scene's closure for tau_f (Eq. S2 mixing length, or the fully
rough l_m = kappa (z - z_s)); its steady state is Eq. M2c, tau = tau_f(z) + tau_g(z)
(:func:`aeolian.kernels.fluid_step`). Why this form:

* momentum: the step is conservative, with the drag the grains actually received, and the wind is 0 below its
  bottom for the grains too (kernels.couple, ``z_zero``), so in steady state the drag on all grains plus the fluid
  stress left at the bottom is tau. (The quasi-steady solve of Eq. M2c from a moving average of the drag density,
  which this replaces, needed tau_g clipped to [0, tau] to stay stable, and the clip let the grains take up to 1.35
  tau: docs/dem.md, "The momentum budget".)
* stability: the drag of the grains in and on the bed responds stiffly to the wind (a gain of order 10-100 per
  unit stress); the step takes that response implicitly (the drag's slope), so no time step makes it oscillate.

Bottom of the wind: mixing length, the wall (u_x = 0, l_m = 0) on the grid edge ``wind.wall_depth`` below the bed
surface z_b, not at the floor (a viscous flow through the whole packed bed would only add stiffness; the bed's own
drag stops it within ~0.3 d); fully rough, z_s + z0 with z_s the uppermost height below which every grain moves
slower than 0.1 u*, bounded by the top of the slow packing (:func:`aeolian.kernels.rough_surface`), averaged over
``coupling.window``.

The same compiled pass sums the time series (Q, moving grains, glued-layer force, total drag; one pass over the
grains instead of two) and guards against blow-ups (NaN, runaway speeds): the first failure is kept in
:attr:`Coupler.failure` and the runner stops with it. What else watches the run (the in-situ profiles and the mean
wind, :class:`ProfileSampler`) is an observer the coupler calls, not part of it. Natural units: d = rho_p = g~ = 1;
fluid density 1/s; stresses per bed area.

Under MPI (``comm``: an mpi4py communicator of more than one rank, docs/mpi.md) each rank's coupler sees only its
own grains: the drag goes to them alone, and what the wind needs from all grains is added across the ranks, in one
Allreduce of a small array per wind solve (the fluid's side of the drag per edge and the grain volume per cell,
from which z_b); every rank then takes the same wind step, so the wind stays identical on all of them. The series
sums are reduced once per row, the blow-up guard's failure at the end of each run chunk; the fully rough closure's
z_s, a per-call height, costs one more reduction (of its per-column extremes) per call. Without `comm`, or with
one rank, nothing of this runs: the serial coupler is unchanged.
"""

from __future__ import annotations

import math
import time

import numpy as np

from aeolian import kernels, wind
from aeolian.scene import Scene

_V_MOVING2 = kernels.COUPLE_PARAMS.index("v_moving2")
_V_LIMIT2 = kernels.COUPLE_PARAMS.index("v_limit2")
_Z_ZERO = kernels.COUPLE_PARAMS.index("z_zero")
# A grain whose centre comes within this many d_max of the reflective top has reached it (series column top_hits).
TOP_BAND = 1.0


class BlowUp(RuntimeError):
    """The granular system blew up; the message names the cause and the fix."""


class Coupler:
    """Drag from the wind, wind from the drag. Call it as the engine's external-force callback on group 'mobile'.

    State that a resumed run needs (:meth:`state` / :meth:`load_state`): the wind profile (the fluid's own state),
    the drag the fluid has collected since its last step, z_s and the counters.
    """

    def __init__(self, scene: Scene, observers=(), comm=None):
        self.scene = scene
        self.s, self.tau, self.nu = scene.fluid.s, scene.fluid.tau, scene.nu
        self.law = scene.drag_triple
        self.u_star = scene.u_star
        self.area = scene.domain.Lx * scene.domain.Ly  # Delta_y = 1 for quasi2d: the normalising width
        dz = scene.wind.dz
        nb = int(math.ceil(scene.wind.top / dz - 1e-9))
        self.edges = dz * np.arange(nb + 1)  # wind grid: u_x on the edges, the fluid stress on the cells
        self.dz = dz
        self.every = scene.coupling.every
        self.wind_calls = scene.coupling.wind_every // scene.coupling.every
        # The wind is the steady Eq. M2c solution at every update (no fluid inertia, as in the paper's closure);
        # the drag's implicit response alone damps it
        self.inertia = 0.0
        re_c, cd_inf, m = self.law
        params = {"dz": dz, "s": self.s, "nu": self.nu, "re_c": re_c, "cd_inf": cd_inf, "m": m,
                  "v_moving2": (0.1 * self.u_star) ** 2, "v_limit2": 0.0,
                  "z_top": scene.wind.top - TOP_BAND * scene.grains.d_max, "z_zero": 0.0}
        self._params = np.array([params[k] for k in kernels.COUPLE_PARAMS])
        self._rough = scene.wind.closure == "fully_rough"
        # z_s (fully rough) is a moving average of the per-call height, time constant coupling.window
        self.zs_weight = min(1.0, scene.coupling.every * scene.dt / scene.coupling.window)
        # columns of one d_max tiling the box, for the fully rough surface height (kernels.rough_surface)
        dom, dmax = scene.domain, scene.grains.d_max
        nx = max(1, int(dom.Lx // dmax))
        ny = max(1, int(dom.Ly // dmax)) if dom.kind == "3d" else 1
        self._columns = (dom.Lx / nx, (dom.Ly if dom.kind == "3d" else scene.box_Ly) / ny, nx, ny)
        self.edge_sums = np.zeros((3, nb + 1))  # the fluid's side of the drag since its last step (kernels.couple)
        self._calls_since_step = 0
        self.zsema = 0.0
        self.calls = 0
        self.solver, self._nodes = _wind_solver(scene, self.edges)
        self.z_s = 0.0
        self.u = self._solve(np.zeros(nb + 1), 0.0)  # law of the wall until grains take momentum
        self.v_limit = 2.0 * float(np.max(self.u)) + 20.0
        self._sums = np.zeros(len(kernels.COUPLE_SUMS))  # time-series sums since the last row, added by the kernel
        self.v2max = 0.0  # the highest grain speed squared the coupling has seen (the run's summary reports it)
        self.failure: str | None = None
        # observers of the loop (ProfileSampler): on_call(coupler, engine, x, v, radius, forces) every call after the
        # drag, on_wind(coupler, engine) after every wind step; their state() is saved with the coupler's
        self.observers = list(observers)
        kernels.warm_up()  # here, not in the first call of the run's loop
        self.tau_f = np.full(nb, self.tau)  # fluid shear stress on the cells between the edges after the last step
        self.tau_wall = self.tau  # the fluid stress on the wall (the bottom of the wind) after the last step
        self.z_b = 0.0
        self.z_w = 0.0  # the bottom of the wind: mixing length, z_b - wall_depth on an edge; fully rough, z_s + z0
        self.wall_depth = scene.wind.wall_depth
        # MPI: the communicator of the ranks (None: serial) and the per-call zmax of the local grains since the
        # last row (a max over ranks per call, then the mean over calls as in the serial series)
        self.comm = comm if comm is not None and comm.Get_size() > 1 else None
        self._zmax_calls: list[float] = []
        if self.comm is not None:
            from mpi4py import MPI

            self._MPI = MPI
            self._col_buf = np.empty(2 * self._columns[2] * self._columns[3])
            self._wind_buf = np.empty(self.edge_sums.size + nb)
            self.reductions = 0  # wind-solve reductions so far (benchmarks)
            self.reduction_seconds = 0.0  # their wall time on this rank, waiting for the slowest rank included
            kernels.warm_up_ranks()

    @property
    def v_limit(self) -> float:
        """Speed beyond which a grain means an energy jump (a blow-up): twice the top wind speed + 20."""
        return math.sqrt(self._params[_V_LIMIT2])

    @v_limit.setter
    def v_limit(self, value: float) -> None:
        self._params[_V_LIMIT2] = value * value

    @property
    def last_taug(self) -> np.ndarray:
        """tau_g = tau - tau_f on the cells after the last fluid step (Eq. M2c's balance; in steady state the drag on
        the grains above each cell per bed area)."""
        return self.tau - self.tau_f

    # ---------------------------------------------------------------- wind
    def _solve(self, taug: np.ndarray, z_s: float) -> np.ndarray:
        return edge_wind(self.solver, self._nodes, self.edges, taug, z_s)

    def _wall_height(self) -> float:
        """The bottom of the wind: mixing length, the grid edge wall_depth below the bed surface z_b; fully rough,
        z_s + z0 (Supplement)."""
        if self._rough:
            return self.z_s + self.scene.wind.z0
        k = min(max(0, int(round((self.z_b - self.wall_depth) / self.dz))), self.edges.size - 1)
        return float(self.edges[k])

    def update_wind(self) -> None:
        """One implicit step of the fluid's momentum balance over the drag collected since the last one
        (kernels.fluid_step): conservative, so in steady state the drag on the grains plus the fluid stress left at
        the wind's bottom is tau; implicit in the drag's response, so the stiff drag of the bed grains cannot make
        it oscillate."""
        self.z_s = self.zsema
        self.z_w = self._wall_height()
        n = max(1.0, self._calls_since_step)
        per = 1.0 / (n * self.area)  # per call and bed area
        sv = self.solver
        self.u, self.tau_f, self.tau_wall = kernels.fluid_step(
            self._u, self.dz, self.z_w, self._rough, self.z_s, self.s, self.tau, self.nu, sv.Rc, sv.kappa,
            sv.substeps, wind.GRADED_PIECES, self.inertia, self.edge_sums[0] * per, self.edge_sums[1] * per,
            self.edge_sums[2] * per)  # Eqs. M2c, S2
        self.edge_sums[:] = 0.0
        self._calls_since_step = 0
        self._params[_Z_ZERO] = self.z_w

    def wind_at(self, z: np.ndarray) -> np.ndarray:
        """u_x at heights z, linear between the uniform grid's edges (constant beyond its ends)."""
        return self._wind_in(*self._cells(np.asarray(z, dtype=float)))

    def _wind_in(self, k: np.ndarray, frac: np.ndarray) -> np.ndarray:
        """u_x at fraction `frac` of wind-grid cells `k` (from :meth:`_cells`), linear between the cell's edges."""
        return self.u[k] + frac * self._du[k]

    @property
    def u(self) -> np.ndarray:
        return self._u

    @u.setter
    def u(self, value) -> None:  # keep the per-cell increments of the interpolation in step with the profile
        self._u = np.asarray(value, dtype=float)
        self._du = np.diff(self._u)

    # ---------------------------------------------------------------- callback
    def __call__(self, engine, out: np.ndarray | None = None) -> np.ndarray:
        # Views of the engine's arrays, read only; the forces go into `out` (the engine's own force array, given by
        # the engines: aeolian.engines.external) or a new array. One compiled call (aeolian.kernels.couple) does the
        # guards, the drag, the fluid's side of it and the sums of the time series: the numpy form of the same
        # arithmetic was ~40 array passes whose fixed cost the engine's steps between two calls did not amortise,
        # and every Python-level operation here is slow on the caches those steps have just evicted.
        x, v, radius, types, f = engine.arrays("x", "v", "radius", "type", "f")
        forces = np.empty((x.shape[0], 3)) if out is None else out
        if self.failure is not None:
            forces[:] = 0.0
            if self.comm is not None:
                self._idle_call()
            return forces
        if self.comm is not None:  # this call's local zmax alone, for the max over ranks (pop_sample)
            zsum, self._sums[5] = self._sums[5], 0.0
        finite, v2max = kernels.couple(x, v, radius, types, f, self._u, self._du, self._params, forces,
                                       self.edge_sums, self._sums)  # Eq. S1 drag; Eq. S5 sums
        if self.comm is not None:
            self._zmax_calls.append(float(self._sums[5]))
            self._sums[5] = zsum
        if not finite or v2max > self._params[_V_LIMIT2]:  # the kernel zeroed the forces
            self._check(finite, v2max, engine)
            if self.comm is not None:
                self._zmax_calls.pop()
                self._idle_call()
            return forces
        if v2max > self.v2max:
            self.v2max = v2max
        self._calls_since_step += 1
        z = x[:, 2]
        if self._rough:
            self.zsema += self.zs_weight * (self.surface_zs(x, v, radius, types) - self.zsema)
        for ob in self.observers:
            ob.on_call(self, engine, x, v, radius, forces)
        self.calls += 1
        if self.calls % self.wind_calls == 0:
            if self.comm is None:
                self.set_bed_surface(z, radius)
            else:
                self._reduce_for_wind(z, radius)
            self.update_wind()
            for ob in self.observers:
                ob.on_wind(self, engine)
        return forces

    def _cells(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wind-grid cell k of each height (clipped to the grid) and the fraction (z - z_k)/dz in [0, 1]."""
        q = np.clip(z / self.dz, 0.0, self.edges.size - 1.0)
        k = np.minimum(q.astype(np.intp), self.edges.size - 2)
        return k, q - k

    def surface_zs(self, x: np.ndarray, v: np.ndarray, radius: np.ndarray, types: np.ndarray) -> float:
        """Fully rough closure: the uppermost height below which every grain moves slower than 0.1 u*, bounded by
        the top of the slow packing (kernels.rough_surface). Under MPI over all ranks' grains (collective)."""
        if self.comm is None:
            return kernels.rough_surface(x, v, radius, types, self._params[_V_MOVING2], *self._columns)
        kernels.rough_columns(x, v, radius, types, self._params[_V_MOVING2], *self._columns, self._col_buf)
        return self._column_mean()

    # ---------------------------------------------------------------- MPI (self.comm set)
    def _column_mean(self) -> float:
        """z_s from this rank's column extremes in _col_buf, reduced (MAX) over the ranks."""
        self.comm.Allreduce(self._MPI.IN_PLACE, self._col_buf, op=self._MPI.MAX)
        return kernels.rough_column_mean(self._col_buf, self._col_buf.size // 2)

    def _reduce_for_wind(self, z: np.ndarray, radius: np.ndarray) -> None:
        """Before a wind step: the fluid's side of the drag (edge_sums) and the grain volume per cell (z_b) of all
        ranks, in one Allreduce of one small array; every rank then holds the same totals."""
        ncell = self.edges.size - 1
        buf, m = self._wind_buf, self.edge_sums.size
        buf[:m] = self.edge_sums.ravel()
        buf[m:] = kernels.cell_volumes(z, radius, self.dz, ncell) if z is not None else 0.0
        t0 = time.perf_counter()
        self.comm.Allreduce(self._MPI.IN_PLACE, buf, op=self._MPI.SUM)
        self.reduction_seconds += time.perf_counter() - t0
        self.reductions += 1
        self.edge_sums[:] = buf[:m].reshape(self.edge_sums.shape)
        self._bed_from_volumes(buf[m:])

    def _bed_from_volumes(self, vol: np.ndarray) -> None:
        """z_b from the grain volume per cell (set_bed_surface's rule, kernels.top_dense_cell)."""
        dense = np.nonzero(vol >= 0.25 * self.area * self.dz)[0]
        self.z_b = float(self.edges[dense[-1] + 1]) if dense.size else 0.0

    def _idle_call(self) -> None:
        """A call on a rank whose grains failed the guard: it adds nothing, but takes part in the collectives
        the other ranks' call makes, so that none of them waits for it (the run stops at the chunk's end)."""
        self._zmax_calls.append(0.0)
        if self._rough:
            self._col_buf[:] = -math.inf
            self._column_mean()
        self.calls += 1
        if self.calls % self.wind_calls == 0:
            self.edge_sums[:] = 0.0
            self._reduce_for_wind(None, None)
            self.update_wind()

    def bed_surface(self, z: np.ndarray, radius: np.ndarray) -> None:
        """set_bed_surface over all grains: this process's (serial), or every rank's (MPI, collective)."""
        if self.comm is None:
            self.set_bed_surface(z, radius)
            return
        vol = kernels.cell_volumes(z, radius, self.dz, self.edges.size - 1)
        self.comm.Allreduce(self._MPI.IN_PLACE, vol, op=self._MPI.SUM)
        self._bed_from_volumes(vol)

    def sync_failure(self) -> str | None:
        """The first rank's failure, now on every rank (MPI, collective; serial: this process's)."""
        if self.comm is not None:
            self.failure = next((f for f in self.comm.allgather(self.failure) if f), None)
        return self.failure

    def _check(self, finite: bool, v2max: float, engine) -> None:
        """The blow-up message, when the kernel's scan found a non-finite position or velocity, or |v| beyond v_limit."""
        if not finite:
            self.failure = (f"blow-up: NaN/inf in grain positions or velocities at step {engine.step()}: the contact "
                            f"integration diverged; lower time.dt (the engine runs with {engine.dt():.4g}, t_c/20 = "
                            f"{self.scene.contact.t_c / 20:.4g}) or raise contact.t_c (softer grains)")
            return
        vmax = math.sqrt(v2max)
        if vmax > self.v_limit:
            self.failure = (f"blow-up: energy jump: a grain moves at {vmax:.3g} sqrt(g d) at step {engine.step()}, "
                            f"beyond {self.v_limit:.3g} (twice the top wind speed + 20); the contacts are under-resolved: "
                            f"lower time.dt (the engine runs with {engine.dt():.4g}, t_c/20 = "
                            f"{self.scene.contact.t_c / 20:.4g}) or raise contact.t_c, and check that no grains overlap "
                            "at the start (re-make the bed)")

    # ---------------------------------------------------------------- diagnostics
    def surface_fluid_stress(self) -> tuple[float, float]:
        """(z_b, tau_f(z_b)): the fluid shear stress at the bed surface z_b, taken as the highest wind-grid
        height where the grain volume fraction is still >= 0.25 (half the settled bed's ~0.55)."""
        centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        return self.z_b, float(np.interp(self.z_b, centres, self.tau_f))

    def wall_fluid_stress(self) -> tuple[float, float]:
        """(z_w, tau_f(z_w)): the fluid stress on the bottom of the wind (mixing length: the wall z_b - wall_depth;
        fully rough: z_s + z0), which no grain takes: with the drag on all grains, tau in steady state."""
        return self.z_w, self.tau_wall

    def set_bed_surface(self, z: np.ndarray, radius: np.ndarray) -> None:
        """z_b: the top edge of the highest wind-grid cell whose grain volume fraction (Eq. S4) is >= 0.25."""
        k = kernels.top_dense_cell(z, radius, self.dz, self.edges.size - 1, 0.25 * self.area * self.dz)
        self.z_b = float(self.edges[k + 1]) if k >= 0 else 0.0

    def initialise(self, z: np.ndarray, radius: np.ndarray) -> None:
        """Start from a wind that the bed already shelters: the law of the wall from the bed surface z_b (u_x = 0
        inside the bed: the steady Eq. M2c / S2 profile with tau_g = tau below z_b), z_s = z_b."""
        self.set_bed_surface(z, radius)
        self.zsema = self.z_s = self.z_b
        taug = np.where(self.edges <= self.z_b + 1e-9, self.tau, 0.0)
        self.u = self._solve(taug, self.z_s)
        self.z_w = self._wall_height()
        self._params[_Z_ZERO] = self.z_w
        self.tau_f = np.where(self.edges[1:] <= self.z_b + 1e-9, 0.0, self.tau)
        self.tau_wall = 0.0

    def pop_sample(self) -> dict:
        """Means of the time-series diagnostics over the calls since the last pop (per bed area where a sum of forces
        or of V v_x), and their number; `top_hits` is a sum (grain-calls at the reflective top); then starts the next
        sums."""
        if self.comm is not None:  # the sums over all ranks; zmax the max over ranks per call (collective)
            MPI = self._MPI
            top = np.array([self._sums[0], self.v2max, *self._zmax_calls])
            self.comm.Allreduce(MPI.IN_PLACE, top, op=MPI.MAX)
            self.comm.Allreduce(MPI.IN_PLACE, self._sums, op=MPI.SUM)
            self._sums[0], self.v2max, self._sums[5] = top[0], top[1], float(np.sum(top[2:]))
            self._zmax_calls = []
        calls, q, moving, glued_fx, drag_fx, zmax, top_hits = self._sums
        n = max(calls, 1.0)
        out = {"Q": q / (n * self.area), "moving": moving / n, "glued_fx": glued_fx / (n * self.area),
               "drag_fx": drag_fx / (n * self.area), "zmax": zmax / n, "samples": int(calls),
               "top_hits": int(top_hits)}
        self._sums[:] = 0.0
        return out

    _STATE = ("u", "edge_sums", "calls_since_step", "zsema", "calls", "z_s", "z_b", "z_w", "tau_f", "tau_wall",
              "v2max")

    def state(self) -> dict:
        """The coupling state; under MPI the whole run's (collective: the ranks' edge sums added, the top speed
        their max), the same on every rank, so that a restart resumes on any number of ranks."""
        edge_sums = self.edge_sums.copy()
        if self.comm is not None:
            self.comm.Allreduce(self._MPI.IN_PLACE, edge_sums, op=self._MPI.SUM)
            self.v2max = self.comm.allreduce(self.v2max, op=self._MPI.MAX)
        out = {"u": self.u.copy(), "edge_sums": edge_sums, "calls_since_step": self._calls_since_step,
               "zsema": self.zsema, "calls": self.calls, "z_s": self.z_s, "z_b": self.z_b, "z_w": self.z_w,
               "tau_f": self.tau_f.copy(), "tau_wall": self.tau_wall, "v2max": self.v2max}
        for ob in self.observers:
            out.update(ob.state())
        return out

    def load_state(self, st: dict) -> None:
        missing = sorted(set(self._STATE).union(*(ob.STATE for ob in self.observers)) - set(st))
        if missing:
            raise ValueError(f"the saved coupling state lacks {missing}: the restart was written by another version "
                             "of the coupling loop; start a new run directory")
        if np.shape(st["u"]) != self.u.shape:
            raise ValueError("the saved coupling state has another wind grid; the scene changed since the "
                             "restart was written: start a new run directory")
        self.u = np.asarray(st["u"], float)
        # under MPI the saved sums are the whole run's: one rank takes them, so that the next reduction adds them once
        self.edge_sums[:] = st["edge_sums"] if self.comm is None or self.comm.Get_rank() == 0 else 0.0
        self._calls_since_step = int(st["calls_since_step"])
        self.zsema, self.calls = float(st["zsema"]), int(st["calls"])
        self.z_s, self.z_b, self.z_w = float(st["z_s"]), float(st["z_b"]), float(st["z_w"])
        self.tau_f = np.asarray(st["tau_f"], float)
        self.tau_wall, self.v2max = float(st["tau_wall"]), float(st["v2max"])
        self._params[_Z_ZERO] = self.z_w
        for ob in self.observers:
            ob.load_state(st)


class ProfileSampler:
    """Observer of the coupling loop: the in-situ height profiles and the mean wind over the same window.

    Parameters
    ----------
    accumulator : aeolian.profiles.ProfileAccumulator
        Takes a frame of this rank's grains (z, radius, v, the drag's x component) every ``every_calls`` coupling
        calls from step ``start_step`` on.
    edges : ndarray
        The wind grid's edges (:attr:`Coupler.edges`).
    every_calls, start_step : int
        The frame interval in coupling calls and the first step of the window (``outputs.profiles``).

    The wind is the same on every rank, so its sums need no reduction; they are part of the restart state
    (keys :attr:`STATE`, saved and loaded with the coupler's).
    """

    STATE = ("wind_sums", "wind_updates")

    def __init__(self, accumulator, edges: np.ndarray, every_calls: int, start_step: int):
        self.accumulator = accumulator
        self.edges = np.asarray(edges, float)
        self.every_calls, self.start_step = max(1, int(every_calls)), int(start_step)
        self.wind_sums = np.zeros((2, self.edges.size))  # u_x and tau_f on the edges, summed over the wind steps
        self.wind_updates = 0

    def on_call(self, coupler: Coupler, engine, x, v, radius, forces) -> None:
        if coupler.calls % self.every_calls == 0 and engine.step() >= self.start_step:
            self.accumulator.add_frame(x[:, 2], radius, v, fx=forces[:, 0], t=engine.step() * coupler.scene.dt)

    def on_wind(self, coupler: Coupler, engine) -> None:
        if engine.step() >= self.start_step:
            self.wind_sums[0] += coupler.u
            self.wind_sums[1, :-1] += coupler.tau_f  # a cell's stress on its lower edge; tau at the top
            self.wind_sums[1, -1] += coupler.tau
            self.wind_updates += 1

    def wind_profile(self, tau: float):
        """The mean wind over the profile window, a DataFrame on the wind grid's edges: z, u_x, tau_f (the fluid
        stress of the cell above each edge; tau at the top) and tau_g = tau - tau_f, in steady state the drag on the
        grains above z per bed area (Eq. M2c). None before the window."""
        if not self.wind_updates:
            return None
        import pandas as pd

        u, tf = self.wind_sums / self.wind_updates
        return pd.DataFrame({"z": self.edges, "u": u, "tau_f": tf, "tau_g": tau - tf, "updates": self.wind_updates})

    def state(self) -> dict:
        return {"wind_sums": self.wind_sums.copy(), "wind_updates": self.wind_updates}

    def load_state(self, st: dict) -> None:
        self.wind_sums[:] = st["wind_sums"]
        self.wind_updates = int(st["wind_updates"])


def solve_nodes(edges: np.ndarray, fine_top: float, stretch: float = 1.1) -> np.ndarray:
    """Indices of the wind-grid edges on which the wind is solved: every edge up to `fine_top` (the bed and the
    dense transport layer), then cells growing by `stretch` (the log-law region, where u_x varies slowly)."""
    dz = edges[1] - edges[0]
    idx = list(range(int(min(len(edges) - 1, math.ceil(fine_top / dz))) + 1))
    step = 1.0
    while idx[-1] < len(edges) - 1:
        step *= stretch
        idx.append(min(len(edges) - 1, idx[-1] + max(1, int(round(step)))))
    return np.array(idx)


def _wind_solver(scene: Scene, edges: np.ndarray):
    """The scene's aeolian.wind.WindSolver on the solve nodes edges[idx] (fine up to bed_depth + 20, stretched
    above: solve cost ~ nodes), and idx."""
    w = scene.wind
    idx = solve_nodes(edges, scene.domain.bed_depth + 20.0)
    return wind.WindSolver(edges[idx], scene.fluid.s, scene.fluid.tau, scene.nu, closure=w.closure, Rc=w.Rc,
                           z0=w.z0), idx


def edge_wind(solver, idx: np.ndarray, edges: np.ndarray, taug: np.ndarray, z_s: float) -> np.ndarray:
    """u_x on the edges from tau_g on the edges: solved on the nodes edges[idx], linear between them."""
    return np.interp(edges, edges[idx], solver.velocity(taug[idx], z_s))
