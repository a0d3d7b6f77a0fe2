"""One tick of a population as one compiled call: the batched backend's `Simulation.tick`.

`Simulation.tick_numpy` runs a tick as a chain of NumPy calls, small kernels and pymunk;
`CompiledTick` runs the same rules as one numba kernel (`_tick`, no fastmath) for all live
cars:

- `_drive`: the batched ray kernel's readings (physics/raycast.py's own `measure_beams`),
  the noise (its variates drawn by `BeamNoise` from each car's generator, in its order), the
  goal bearing (the geodesic field's `field_lookup` or the route field's `route_bearing`),
  the network inputs, the forward pass, the steering and the bicycle step;
- the wall test: physics/wall_contact.py's `move_cars`, Chipmunk's contact test repeated, in
  place of the World's pymunk spaces (which this path never steps);
- `_settle`: the progress at the new pose and the episode bookkeeping (episode.py's
  `_account`).

`CompiledTick.run` loops `_tick`'s rules over a whole episode in one call (`_episode`),
coming back to Python only when a car's noise pool needs its next block.

Every value is computed by the same scalar IEEE operations in the same order as the NumPy
path (no fastmath, no reassociation, no fused multiply-add; the forward pass sums each
neuron as `network._layer` does), with libm's sin, cos, tan, atan, atan2 and hypot, which are
NumPy's float64 loops where NumPy has no AVX-512 dispatch for them: so states, ranges,
steering, hits, progress and outcomes are the NumPy tick's, to the bit
(tests/agents/test_compiled_tick.py). Where NumPy runs AVX-512 loops (its SVML tan and
arctan may differ from libm by an ulp) `available()` is False and Simulation keeps the
NumPy tick.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from symnav.agents.bookkeeping import account
from symnav.physics.raycast import measure_beams
from symnav.physics.wall_contact import WallContacts, leave, move_cars
from symnav.tracks.infra.jit import kernel
from symnav.tracks.progress import FLAT_SLOPE, field_lookup
from symnav.tracks.route import route_bearing

Simulation = Any  # agents.episode.Simulation (episode.py imports this module, not back)
Episode = Any  # agents.episode.Episode
TickArrays = tuple  # the fields of an agents.episode.Tick, in its order

_NO_NOISE, _FACTOR, _ADDITIVE = 0, 1, 2
_account_nb = kernel(account, error_model="numpy")
_lookup_nb = kernel(field_lookup, error_model="numpy")
_route_bearing_nb = kernel(route_bearing, error_model="numpy")


def available() -> bool:
    """True where NumPy's float64 sin, cos, tan and arctan loops are libm's (no AVX-512
    dispatch: NumPy's SVML loops may differ from libm by an ulp), so the kernels' values
    are the NumPy tick's."""
    from numpy._core._multiarray_umath import __cpu_features__

    return not any(on for name, on in __cpu_features__.items() if name.startswith("AVX512"))


@kernel(error_model="numpy")
def _clip(v: float, lo: float, hi: float) -> float:
    """np.clip of one float64: NaN stays NaN, -0.0 below +0.0 becomes +0.0 (maximum first)."""
    if not v != v:
        v = v if v > lo else lo
    if not v != v:
        v = v if v < hi else hi
    return v


@kernel(error_model="numpy")
def _forward_one(
    mats: tuple, biases: tuple, has_bias: bool, car: int, m0: int, x: np.ndarray,
    y: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """network.forward of car `car`'s network on inputs x (its first layer's width used):
    every neuron summed in `network._layer`'s order, four neurons side by side as there;
    returns the buffer holding the outputs."""
    m = m0
    for layer in range(len(mats)):
        w = mats[layer][car]
        n_out, k = w.shape[0], w.shape[1]
        b = biases[layer][car]
        h = m // 2
        i = 0
        while i + 4 <= n_out:
            z0 = z1 = z2 = z3 = 0.0
            for j in range(h):
                xa, xb, r = x[j], x[m - 1 - j], m - 1 - j
                z0 += w[i, j] * xa + w[i, r] * xb
                z1 += w[i + 1, j] * xa + w[i + 1, r] * xb
                z2 += w[i + 2, j] * xa + w[i + 2, r] * xb
                z3 += w[i + 3, j] * xa + w[i + 3, r] * xb
            if m % 2:
                c = x[h]
                z0 += w[i, h] * c
                z1 += w[i + 1, h] * c
                z2 += w[i + 2, h] * c
                z3 += w[i + 3, h] * c
            for j in range(m, k):
                c = x[j]
                z0 += w[i, j] * c
                z1 += w[i + 1, j] * c
                z2 += w[i + 2, j] * c
                z3 += w[i + 3, j] * c
            if has_bias:
                z0 += b[i]
                z1 += b[i + 1]
                z2 += b[i + 2]
                z3 += b[i + 3]
            y[i] = 0.5 * math.tanh(0.5 * z0)
            y[i + 1] = 0.5 * math.tanh(0.5 * z1)
            y[i + 2] = 0.5 * math.tanh(0.5 * z2)
            y[i + 3] = 0.5 * math.tanh(0.5 * z3)
            i += 4
        while i < n_out:
            z = 0.0
            for j in range(h):
                z += w[i, j] * x[j] + w[i, m - 1 - j] * x[m - 1 - j]
            if m % 2:
                z += w[i, h] * x[h]
            for j in range(m, k):
                z += w[i, j] * x[j]
            if has_bias:
                z += b[i]
            y[i] = 0.5 * math.tanh(0.5 * z)
            i += 1
        x, y = y, x
        m = n_out
    return x


@kernel(error_model="numpy")
def _bearing_into(
    kind: int, active: np.ndarray, states: np.ndarray, geo: tuple, route: np.ndarray,
    route_cell: float, flat: float, out: np.ndarray,
) -> None:  # fmt: skip
    """Simulation.goal_bearing of the active cars into out: the geodesic field's
    `goal_bearing` (kind 1) or the route field's `bearing` (kind 2), in their operations."""
    k = active.shape[0]
    x, y, h = np.empty(k), np.empty(k), np.empty(k)
    for i in range(k):
        car = active[i]
        x[i], y[i], h[i] = states[car, 0], states[car, 1], states[car, 2]
    if kind == 2:
        _route_bearing_nb(x, y, h, route, route_cell, out)
        return
    (weight, value, filled, stride, cell, rows, cols, width, height, gx, gy, r2,
     total) = geo  # fmt: skip
    px, py, d = np.empty(4 * k), np.empty(4 * k), np.empty(4 * k)
    for i in range(k):  # (x+c, y), (x-c, y), (x, y+c), (x, y-c)
        px[i], py[i] = x[i] + cell, y[i]
        px[k + i], py[k + i] = x[i] - cell, y[i]
        px[2 * k + i], py[2 * k + i] = x[i], y[i] + cell
        px[3 * k + i], py[3 * k + i] = x[i], y[i] - cell
    _lookup_nb(px, py, False, d, weight, value, filled, stride, cell, rows, cols, width,
               height, gx, gy, r2, total)  # fmt: skip
    for i in range(k):
        dx, dy = d[i] - d[k + i], d[2 * k + i] - d[3 * k + i]
        if math.hypot(dx, dy) > flat:
            a = math.atan2(-dy, -dx) - h[i]
            a = math.pi - (math.pi - a) % (2.0 * math.pi)  # progress._wrap_angle
            out[i] = a + 2.0 * math.pi if a <= -math.pi else a
        else:
            out[i] = 0.0


@kernel(error_model="numpy")
def _drive(
    do_sense: bool, do_net: bool, do_move: bool, active: np.ndarray, states: np.ndarray,
    half_length: float, ray: tuple, origins: np.ndarray, headings: np.ndarray,
    noise: int, noise_mean: float, noise_std: float, noise_scale: float, max_range: float,
    z: np.ndarray, ranges: np.ndarray, mats: tuple, biases: tuple, has_bias: bool, m0: int,
    inv_range: float, bearing_kind: int, geo: tuple, route: np.ndarray, route_cell: float,
    flat: float, bearing: np.ndarray, inv_pi: float, gain: float, width: int,
    max_steer: float, ratio: float, step: float, step_lr: float, steering: np.ndarray,
    new: np.ndarray,
) -> None:  # fmt: skip
    """The active cars' readings (`do_sense`: raycast and noise into `ranges`), steering
    (`do_net`: inputs and forward pass into `steering`) and new states (`do_move`: bicycle
    into `new`), each as the NumPy tick computes it; see the module docstring."""
    k = active.shape[0]
    n_beams = ranges.shape[1]
    if do_sense:
        for i in range(k):  # vehicle.front_centres
            car = active[i]
            theta = states[car, 2]
            origins[i, 0] = states[car, 0] + half_length * math.cos(theta)
            origins[i, 1] = states[car, 1] + half_length * math.sin(theta)
            headings[i] = theta
        (offsets, fan, seg, normals, x0, y0, cell, nx, ny, pad, start, ids, stamp, cand,
         beams, win) = ray  # fmt: skip
        measure_beams(origins[:k], headings[:k], offsets, max_range, fan, seg, normals, x0,
                     y0, cell, nx, ny, pad, start, ids, stamp, cand, beams, win,
                     ranges[:k])  # fmt: skip
        if noise != _NO_NOISE:  # BeamNoise.apply
            for i in range(k):
                for b in range(n_beams):
                    if noise == _FACTOR:
                        v = ranges[i, b] * (noise_mean + noise_std * z[i, b])
                    elif noise_mean != 0.0:
                        v = ranges[i, b] + noise_scale * (z[i, b] + noise_mean)
                    else:
                        v = ranges[i, b] + noise_scale * z[i, b]
                    ranges[i, b] = _clip(v, 0.0, max_range)
    if do_net:
        if bearing_kind:
            _bearing_into(bearing_kind, active, states, geo, route, route_cell, flat, bearing)
        x = np.empty(width)
        y = np.empty(width)
        for i in range(k):  # Simulation.network_inputs, forward, steering_from_outputs
            for b in range(n_beams):
                x[b] = ranges[i, b] * inv_range
            if bearing_kind:
                x[n_beams] = bearing[i] * inv_pi * gain
            out = _forward_one(mats, biases, has_bias, active[i], m0, x, y)
            steering[i] = _clip(max_steer * (out[0] - out[1]), -max_steer, max_steer)
    if do_move:
        for i in range(k):  # vehicle.bicycle_step (clipped=True)
            car = active[i]
            delta = steering[i]
            beta = math.atan(ratio * math.tan(delta))
            theta = states[car, 2]
            course = theta + beta
            new[i, 0] = states[car, 0] + step * math.cos(course)
            new[i, 1] = states[car, 1] + step * math.sin(course)
            new[i, 2] = theta + step_lr * math.sin(beta)
            new[i, 3] = delta


@kernel(error_model="numpy")
def _settle(
    active: np.ndarray, new: np.ndarray, states: np.ndarray, hit: np.ndarray, geodesic: bool,
    field: tuple, sx: float, sy: float, raw: np.ndarray, total: float, gx: float, gy: float,
    r2: float, best: np.ndarray, last_gain: np.ndarray, ticks: np.ndarray, stall_ticks: int,
    max_ticks: int, collided: np.ndarray, success: np.ndarray, now: np.ndarray,
    at_goal: np.ndarray, stalled: np.ndarray, capped: np.ndarray, ended: np.ndarray,
) -> None:  # fmt: skip
    """The new states into `states`, the progress at them (`raw`) and `_account`."""
    k = active.shape[0]
    x = np.empty(k)
    y = np.empty(k)
    for i in range(k):
        car = active[i]
        for c in range(4):
            states[car, c] = new[i, c]
        x[i] = new[i, 0]
        y[i] = new[i, 1]
    if geodesic:
        (weight, value, filled, stride, cell, rows, cols, width, height, fgx, fgy, fr2,
         ftotal) = field  # fmt: skip
        _lookup_nb(x, y, True, raw, weight, value, filled, stride, cell, rows, cols, width,
                   height, fgx, fgy, fr2, ftotal)  # fmt: skip
    else:
        for i in range(k):  # tracks.progress.straight_progress
            raw[i] = math.hypot(x[i] - sx, y[i] - sy)
    _account_nb(active, x, y, hit, raw, total, gx, gy, r2, best, last_gain, ticks,
                stall_ticks, max_ticks, collided, success, now, at_goal, stalled, capped,
                ended)  # fmt: skip


@kernel(error_model="numpy")
def _episode(
    drive: tuple, walls_head: tuple, walls_tail: tuple, settle: tuple, active: np.ndarray,
    k: int, noisy: bool, pool: np.ndarray, used: np.ndarray, size: int, z: np.ndarray,
    ended: np.ndarray, tick: int, gone: tuple, counts: np.ndarray,
) -> int:  # fmt: skip
    """Ticks (`_tick`'s rules) until no car of active[:k] drives, or a car's noise pool
    needs a refill (return 3, before that tick) or the wall test refuses a target (its code,
    before that tick's bookkeeping). counts = (cars still active, ticks done, wall ticks).
    The buffers in the tuples have a row per car of the batch; a tick uses the first k."""
    steps, touching, walls_active = gone
    n_beams = z.shape[1]
    done = 0
    while k > 0:
        cars = active[:k]
        if noisy:  # BeamNoise._draw: the next `beams` variates of each car's pool
            for i in range(k):
                if used[cars[i]] + n_beams > size:
                    counts[0], counts[1], counts[2] = k, done, tick
                    return 3
            for i in range(k):
                car = cars[i]
                for b in range(n_beams):
                    z[i, b] = pool[car, used[car] + b]
                used[car] += n_beams
        _drive(True, True, True, cars, *drive)
        code = move_cars(cars, *walls_head, tick + 1, *walls_tail)
        if code:
            counts[0], counts[1], counts[2] = k, done, tick
            return code
        tick += 1
        _settle(cars, *settle)
        j = 0
        for i in range(k):  # World.deactivate of the ended cars; the others keep their order
            car = cars[i]
            if ended[i]:
                leave(car, steps, touching, walls_active)
            else:
                active[j] = car
                j += 1
        k = j
        done += 1
    counts[0], counts[1], counts[2] = k, done, tick
    return 0


class _Silent:
    """A clock that keeps no time (the kernels' first loads are not a tick's parts)."""

    def lap(self, part: str) -> None:
        pass


class CompiledTick:
    """`Simulation.tick` (and `run`) on the batched backend as compiled calls: the same
    results as `Simulation.tick_numpy`, the World's pymunk spaces replaced by `walls`."""

    def __init__(self, simulation: Simulation) -> None:
        self.simulation = simulation
        setup = simulation.setup
        sensor, vehicle, track = setup.sensor, setup.vehicle, setup.track
        world, start = simulation.world, track.start
        self.walls = WallContacts(
            world.segments, simulation.capacity, vehicle,
            (float(start.position[0]), float(start.position[1]), float(start.heading)),
            max_substep=world.max_substep,
        )  # fmt: skip
        """The cars' wall test in place of the World's pymunk spaces, which this path never
        steps (physics/wall_contact.py: the same hits)."""
        rf = simulation.rangefinder
        g, sc = rf._grid, rf._scratch
        ray = (rf.offsets, rf._fan, rf.segments, rf._normals, g.x0, g.y0, g.cell, g.nx, g.ny,
               g.pad, g.start, g.ids, sc.stamp, sc.cand, sc.beams, sc.win)  # fmt: skip
        self._beams = sensor.beams
        if sensor.noise_free:
            self._noise = _NO_NOISE
        else:
            self._noise = _FACTOR if sensor.noise == "factor" else _ADDITIVE
        field = simulation.geodesic
        geo = (*field._kernel_args, float(field.total))
        if not sensor.goal_bearing:
            kind = 0
        else:
            kind = 1 if simulation.route is None else 2
        route = simulation.route
        offsets = np.full((1, 1, 2), np.nan) if route is None else route.offset
        # _drive's arguments after (flags, active), with per-tick buffers as None
        self._drive = [
            None, vehicle.length / 2.0, ray, None, None, self._noise, float(sensor.noise_mean),
            float(sensor.noise_std), float(sensor.noise_std * sensor.max_range),
            float(sensor.max_range), None, None, None, None, None,
            setup.network.mirrored_inputs, 1.0 / sensor.max_range, kind, geo,
            np.ascontiguousarray(offsets), float(route.cell if route else 1.0),
            FLAT_SLOPE * 2.0 * field.cell, None, 1.0 / math.pi, float(sensor.bearing_gain),
            max(setup.network.layers), float(vehicle.max_steer),
            vehicle.lr / (vehicle.lf + vehicle.lr), vehicle.speed * vehicle.dt,
            vehicle.speed * vehicle.dt / vehicle.lr, None, None,
        ]  # fmt: skip
        goal = track.goal
        # _settle's arguments after active, per-tick buffers and episode arrays as None
        self._settle = [
            None, None, None, setup.episode.progress == "geodesic", geo,
            float(track.start.position[0]), float(track.start.position[1]), None,
            float(simulation.total), float(goal.position[0]), float(goal.position[1]),
            float(goal.radius * goal.radius), None, None, None, setup.episode.stall_ticks,
            simulation.max_ticks, None, None, None, None, None, None, None,
        ]  # fmt: skip
        self._empty = np.zeros((0, 0))
        self._biases: tuple[object, tuple] = (None, ())
        self._staged = False  # whether the kernels of a timed tick's parts are loaded

    def _bias_tuple(self, episode: Episode) -> tuple[tuple, bool]:
        """The biases as the kernel takes them: the network's, or zeros beside each matrix."""
        weights = episode.weights
        if weights.biases is not None:
            return weights.biases, True
        if self._biases[0] is not weights:
            self._biases = (weights, tuple(np.zeros(m.shape[:2]) for m in weights.matrices))
        return self._biases[1], False

    def _args(self, episode: Episode, bufs: dict) -> tuple[tuple, tuple, tuple, tuple]:
        """The kernels' argument tuples (drive, walls head, walls tail, settle) on `bufs`."""
        biases, has_bias = self._bias_tuple(episode)
        d = self._drive
        d[0], d[3], d[4], d[10], d[11] = (
            episode.states,
            bufs["origins"],
            bufs["headings"],
            bufs["z"],
            bufs["ranges"],
        )
        d[12], d[13], d[14] = episode.weights.matrices, biases, has_bias
        d[22], d[30], d[31] = bufs["bearing"], bufs["steering"], bufs["new"]
        head, tail = self.walls.move_args(bufs["hit"])
        t = self._settle
        t[0], t[1], t[2], t[7] = bufs["new"], episode.states, bufs["hit"], bufs["raw"]
        t[12], t[13], t[14] = episode.best, episode.last_gain, episode.ticks
        t[17], t[18] = episode.collided, episode.success
        t[19], t[20], t[21], t[22], t[23] = (
            bufs["now"],
            bufs["at_goal"],
            bufs["stalled"],
            bufs["capped"],
            bufs["ended"],
        )
        return (bufs["new"], *head), tail, tuple(d), tuple(t)

    def _buffers(self, rows: int, ranges: np.ndarray | None, steering: np.ndarray | None):
        """Fresh arrays of `rows` rows for one tick (or a compiled episode)."""
        floats = ("now", "raw", "bearing")
        flags = ("hit", "at_goal", "stalled", "capped", "ended")
        bufs = {name: np.empty(rows) for name in floats}
        bufs.update({name: np.empty(rows, dtype=bool) for name in flags})
        bufs["origins"], bufs["headings"] = np.empty((rows, 2)), np.empty(rows)
        bufs["ranges"] = np.empty((rows, self._beams)) if ranges is None else ranges
        bufs["steering"] = np.empty(rows) if steering is None else steering
        bufs["new"] = np.empty((rows, 4))
        bufs["z"] = self._empty
        return bufs

    def __call__(
        self, episode: Episode, ranges: np.ndarray | None = None, steering: np.ndarray | None = None
    ) -> TickArrays:
        """`Simulation.tick(episode, ranges, steering)` on the compiled path: the fields of
        its Tick."""
        sim = self.simulation
        if episode.done:
            raise ValueError("the episode has ended: no car is active")
        clock = sim.clock
        if clock is not None:
            if not self._staged:  # load the stage kernels before the first timed tick
                self._staged = True
                self._stages(episode, episode.active[:0], self._buffers(0, None, None), _Silent())
            clock.start()
        active = episode.active
        k = active.shape[0]
        sense, net = ranges is None, steering is None
        if not sense:
            ranges = np.ascontiguousarray(ranges, dtype=float)
        if not net:
            limit = sim.setup.vehicle.max_steer
            steering = np.clip(np.asarray(steering, dtype=float), -limit, limit)
        bufs = self._buffers(k, ranges, steering)
        if sense and self._noise != _NO_NOISE:
            bufs["z"] = episode.noise._draw(active)
        if clock is None:
            walls_head, walls_tail, drive, settle = self._args(episode, bufs)
            code = _tick(sense, net, active, drive, walls_head, walls_tail, settle,
                         self.walls.tick + 1)  # fmt: skip
        else:
            code = self._stages(episode, active, bufs, clock, sense, net)
        self.walls.check(code, active, bufs["new"])
        self.walls.tick += 1
        ended = bufs["ended"]
        result = (active, bufs["ranges"], bufs["steering"], bufs["new"], bufs["now"],
                  bufs["hit"], bufs["at_goal"], bufs["stalled"], bufs["capped"])  # fmt: skip
        if ended.any():
            self.walls.deactivate(active[ended])
            episode.active = active[~ended]
            episode.live_weights = None
        episode.tick += 1
        if clock is not None:
            clock.lap("bookkeeping")
        return result

    def _stages(
        self, episode: Episode, active: np.ndarray, bufs: dict, clock: Any,
        sense: bool = True, net: bool = True,
    ) -> int:  # fmt: skip
        """A tick as `_tick`, one kernel a part of TICK_PARTS, each timed into `clock` (with
        no car, only the kernels' first loads)."""
        walls_head, walls_tail, drive, settle = self._args(episode, bufs)
        _drive(sense, False, False, active, *drive)
        clock.lap("sense")
        _drive(False, net, False, active, *drive)
        clock.lap("network")
        _drive(False, False, True, active, *drive)
        clock.lap("vehicle")
        code = move_cars(active, *walls_head, self.walls.tick + 1, *walls_tail)
        clock.lap("collision")
        if not code:
            _settle(active, *settle)
        return code

    def run(self, episode: Episode) -> None:
        """Drive `episode` to its end in compiled loops (returning to Python only to refill a
        car's noise pool): what ticking it until done does, without the Tick of each tick."""
        n = episode.states.shape[0]
        bufs = self._buffers(n, None, None)
        noisy = self._noise != _NO_NOISE
        if noisy:
            pool, used, size = episode.noise.pool
            bufs["z"] = np.empty((n, self._beams))
        else:
            pool, used, size = self._empty, np.zeros(0, dtype=np.intp), 0
        walls_head, walls_tail, drive, settle = self._args(episode, bufs)
        active = np.array(episode.active, dtype=np.int64)
        counts = np.zeros(3, dtype=np.int64)
        k = active.size
        while k:
            code = _episode(drive, walls_head, walls_tail, settle, active, k, noisy, pool, used,
                            size, bufs["z"], bufs["ended"], self.walls.tick,
                            self.walls.leave_args, counts)  # fmt: skip
            k, done, self.walls.tick = int(counts[0]), int(counts[1]), int(counts[2])
            episode.tick += done
            if done:
                episode.live_weights = None
            episode.active = active[:k].copy()
            if code == 3:
                episode.noise.refill(episode.active)
            elif code:
                self.walls.check(code, episode.active, bufs["new"][:k])


@kernel(error_model="numpy")
def _tick(
    sense: bool, net: bool, active: np.ndarray, drive: tuple, walls_head: tuple,
    walls_tail: tuple, settle: tuple, tick: int,
) -> int:  # fmt: skip
    """One whole tick: `_drive`, the wall test (`wall_contact.move_cars`; its error code, nothing
    changed, when a target is refused) and `_settle`."""
    _drive(sense, net, True, active, *drive)
    code = move_cars(active, *walls_head, tick, *walls_tail)
    if code:
        return code
    _settle(active, *settle)
    return 0
