"""The eight Polaroid ultrasonic range finders, from the physics (§6.4.5, §7.3, sensors.md).

One burst is a fan of rays cast from the transducer's face against the arena (group 0 geoms, all
static: :mod:`twin.sensors.ray_caster`, the same hits as MuJoCo's ``mj_multiRay``). Each hit
returns sound to *every* transducer of the ring, which is how crosstalk arises:

* the transducer's directivity is that of a circular piston, the Polaroid 600-series
  transducer's published model: D(theta) = 2 J1(k a sin theta) / (k a sin theta), a = 19.2 mm,
  k = 2 pi / lambda (Polaroid *Ultrasonic Ranging System* handbook; first null 12.6 degrees at
  50 kHz);
* a surface is rough where its irregularities h exceed lambda / (8 cos gamma) (Rayleigh
  criterion, §7.3; h from the geom's user data): it scatters diffusely (Lambertian) towards
  every receiver in front of it;
* a smooth surface reflects specularly: a receiver hears it only if the mirrored ray points at
  it (within the transducer's aperture or the fan's spacing);
* the sound goes on after its first reflection, and the receivers hear it after a second
  (room reverberation, §7.3b: late echoes raise EERUF's rejections at shorter periods and longer
  ranges): from a smooth surface along the mirrored ray (the image of the transducer), from a
  rough one along a fixed cosine-weighted pattern of ``second_bounce_rays`` directions about the
  normal, each carrying its share of the scattered power (cast from the fan's middle elevation
  only, for its column: a third of the cost); at the second surface the receivers
  hear it by the same diffuse and specular rules. Arrivals too weak to matter (1% of the
  threshold's amplitude at the highest gain) are dropped. Third and later reflections are not
  followed;
* intensities add incoherently; the receiver's envelope rises with the transducer's ring-up
  (Q cycles) for the burst's pulses (16 long mode, 4 short mode) and decays after;
* the detection is the first time the envelope times the receiver gain crosses the threshold,
  after the blanking (2.38 ms long mode, BINH at 0.4 ms short mode) and after the transducer's
  own ringing has died away (which sets the short mode's minimum range). The gain rises in
  proportion to time to make up for spreading, from the end of the module's internal blanking
  (2.38 ms) on; before that (short mode only) it is held, so a close echo crosses the threshold
  earlier in its rise than the echo the ranging was calibrated on: the short mode reads short
  at close range (Fig 7.6) while both modes agree where the gain ramp runs;
* a range is c (t - t_cal) / 2 with c = 343.11 m/s and t_cal the detection delay of a
  reference echo (a cardboard wall at 1.5 m, square on), per mode: the calibration at a known
  distance of §7.3; the range timer's 250 kHz clock quantises it; a seeded timing jitter is
  added. Echoes from anything else (a painted wall, an oblique one) cross the threshold at
  another point of their rise, and read a few millimetres off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.special import j1

from controllers.compiled import new_record, record_array
from model.mjcf import USER_GEOM_ROUGHNESS
from model.params import DEFAULT_PARAMS
from model.thesis import SONAR_COUNT
from twin.mujoco_c import MjViews, mj_views
from twin.sensors.ray_caster import arena_geometry
from twin.sensors.sonar_kernels import (DETECTOR_RECORD, SONAR_RECORD, BurstScratch, FanTables, Sonar, StoreArrays,
                                        burst_into_store, detect_at, detect_windows, forget_before, peak_level,
                                        receiver_level, square_wall_echo)


@dataclass(frozen=True)
class SonarMode:
    name: str
    pulses: int
    blanking_s: float


LONG_MODE = SonarMode("long", 16, 2.38e-3)  # the module as made (§6.4.5)
SHORT_MODE = SonarMode("short", 4, 0.4e-3)  # the robot's own transmit circuit, BINH at 0.4 ms
MODES = {"long": LONG_MODE, "short": SHORT_MODE}


@dataclass(frozen=True)
class SonarParams:
    speed_of_sound_m_s: float = 343.11  # §7.3, calibrated at a known temperature
    frequency_hz: float = 49.1e3  # §6.4.5
    wavelength_m: float = 0.00686  # §6.4.5 (the thesis rounds to 50 kHz for lambda)
    transducer_radius_m: float = 0.0192  # Polaroid 600-series instrument transducer face
    fan_half_width_deg: float = 24.0  # CHOSEN: to the second null of the piston pattern
    fan_step_deg: float = 2.0  # CHOSEN: a sixth of the main lobe's width; cost grows with the ray count
    elevations_deg: tuple[float, ...] = (-4.0, 0.0, 4.0)
    max_range_m: float = DEFAULT_PARAMS.head.sonar_reach_m  # §7.3: both modes reached 10.5 m on good reflectors
    range_timer_hz: float = 250e3  # §6.4.6: 250 kHz range-timer clock
    q_cycles: float = 6.0  # CHOSEN: ring-up time constant of the transducer, in cycles
    # CHOSEN: the threshold, as a fraction of the envelope peak of the calibration echo (a
    # cardboard wall square on at the calibration range, long mode). Calibration target: the
    # short mode's close-range error of Fig 7.6 (about -1 to -1.5 cm at 10 cm).
    detection_fraction: float = 0.4
    calibration_range_m: float = 1.5  # CHOSEN: the known distance of the calibration
    gain_ramp_end_s: float = 0.038  # CHOSEN: the module's gain stops rising after about 38 ms (6.5 m)
    diffuse_albedo: float = 1.0  # CHOSEN: Lambertian scattering of a rough surface
    specular_reflectivity: float = 1.0
    timing_jitter_s: float = 2e-6  # CHOSEN: threshold-crossing jitter
    # The transducer rings on after its own burst; the receiver cannot hear an echo until the
    # ringing has decayed below the threshold: from the transmit level (CHOSEN: 60 dB above the
    # threshold) with this time constant in cycles (fitted by hand to the short mode's 10 cm
    # minimum range, §7.3). The long mode's 2.38 ms blanking outlasts it.
    transmit_over_threshold_db: float = 60.0
    ring_down_cycles: float = 3.4
    start_offset_m: float = 0.002  # rays start just outside the transducer face
    # CHOSEN: secondary rays per rough first hit (0: first reflections only). Twelve keep a burst
    # within a few hundred microseconds; the pattern's spacing (about 30 degrees) is the
    # acceptance of a specular second surface.
    second_bounce_rays: int = 12
    second_bounce_floor: float = 1e-4  # of the intensity that alone reaches the threshold at full gain

    def ring_down_s(self, mode: "SonarMode") -> float:
        """When the transducer's own ringing falls below the threshold, after its INIT."""
        decays = self.transmit_over_threshold_db / 20.0 * math.log(10.0)
        return mode.pulses / self.frequency_hz + self.ring_down_cycles / self.frequency_hz * decays

    def listen_from_s(self, mode: "SonarMode") -> float:
        """The receiver opens at the later of the blanking and the end of the ringing."""
        return max(mode.blanking_s, self.ring_down_s(mode))

    @property
    def max_time_s(self) -> float:
        return 2.0 * self.max_range_m / self.speed_of_sound_m_s


def scatter_pattern(rays: int) -> np.ndarray:
    """``rays`` directions (rays x 3, z the surface normal) cosine-weighted over the hemisphere:
    a Fibonacci spiral in the unit disc lifted onto it, so that each carries an equal share of a
    Lambertian surface's scattered power. Fixed, so that every run hears the same reverberation."""
    if rays <= 0:
        return np.zeros((0, 3))
    k = np.arange(rays)
    r = np.sqrt((k + 0.5) / rays)
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1.0 - r ** 2)], axis=1)


def piston_directivity(theta: np.ndarray, params: SonarParams) -> np.ndarray:
    """Pressure directivity of a circular piston (1 on axis), exactly (see :class:`_Directivity`)."""
    x = 2 * math.pi / params.wavelength_m * params.transducer_radius_m * np.sin(np.asarray(theta, dtype=float))
    out = np.ones_like(x)
    nz = np.abs(x) > 1e-9
    out[nz] = 2.0 * j1(x[nz]) / x[nz]
    return out


class _Directivity:
    """The piston's intensity pattern D^2 tabulated over 0..90 degrees (interpolated: fast)."""

    def __init__(self, params: SonarParams, points: int = 4096):
        self.theta = np.linspace(0.0, math.pi / 2, points)
        step = self.theta[1] - self.theta[0]
        if not np.array_equal(self.theta[:-1], np.arange(points - 1) * step):  # what the kernels' _interp takes
            raise RuntimeError("np.linspace no longer gives each point as its index times the step")
        self.intensity = piston_directivity(self.theta, params) ** 2

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        return np.interp(theta, self.theta, self.intensity, right=0.0)


@dataclass
class Arrivals:
    """Echo arrivals as arrays: receiver index, absolute time (s), intensity, transmitter, path (m)."""

    receiver: np.ndarray
    time_s: np.ndarray
    intensity: np.ndarray
    transmitter: np.ndarray
    path_m: np.ndarray

    @classmethod
    def empty(cls) -> "Arrivals":
        z = np.zeros(0)
        return cls(z.astype(int), z, z, z.astype(int), z)

    @classmethod
    def concatenate(cls, parts: list["Arrivals"]) -> "Arrivals":
        parts = [p for p in parts if len(p.time_s)]
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("receiver", "time_s", "intensity", "transmitter", "path_m")))

    def select(self, mask: np.ndarray) -> "Arrivals":
        return Arrivals(self.receiver[mask], self.time_s[mask], self.intensity[mask], self.transmitter[mask],
                        self.path_m[mask])

    def __len__(self) -> int:
        return len(self.time_s)


class ArrivalStore:
    """The echoes still travelling, in the order they were made: what every receiver may yet
    hear. Bursts write into it, range timers read from it (compiled, no copies per reading);
    :attr:`arrays` is what the kernels read (twin.sensors.sonar_kernels.StoreArrays)."""

    FIELDS = ("receiver", "time_s", "intensity", "transmitter", "path_m")

    @property
    def size(self) -> int:
        return int(self.arrays.size[0])

    @size.setter
    def size(self, value: int) -> None:
        self.arrays.size[0] = value

    def __init__(self, capacity: int = 4096):
        z = np.zeros
        self.arrays = StoreArrays(z(capacity, dtype=np.int64), z(capacity), z(capacity), z(capacity, dtype=np.int64),
                                  z(capacity), z(1, dtype=np.int64))

    @classmethod
    def holding(cls, arrivals: Arrivals) -> "ArrivalStore":
        """A store holding ``arrivals``."""
        store = cls(max(1, len(arrivals)))
        for name in cls.FIELDS:
            getattr(store.arrays, name)[:len(arrivals)] = getattr(arrivals, name)
        store.size = len(arrivals)
        return store

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more arrivals (the store grows, keeping what it holds; :attr:`arrays`
        is then a new tuple)."""
        need = self.size + extra
        if need <= len(self.arrays.time_s):
            return
        capacity = max(2 * len(self.arrays.time_s), need)
        grown = []
        for name in self.FIELDS:
            old = getattr(self.arrays, name)
            new = np.empty(capacity, dtype=old.dtype)  # nothing past ``size`` is read: no need to clear it
            new[:self.size] = old[:self.size]
            grown.append(new)
        self.arrays = StoreArrays(*grown, self.arrays.size)

    def forget_before(self, horizon_s: float) -> None:
        """Drop the arrivals at or before ``horizon_s``."""
        forget_before(self.arrays, horizon_s)

    def arrivals(self) -> Arrivals:
        """A copy of what is stored."""
        return Arrivals(*(getattr(self.arrays, name)[:self.size].copy() for name in self.FIELDS))


@dataclass
class SonarReading:
    sensor: int  # 0..7 (sensor 1 is index 0)
    fire_time_s: float
    range_m: float | None  # None: no echo before the range timer ran out
    detect_time_s: float | None
    source: int | None = None  # which transmitter's sound was detected (ground truth, for analysis)
    host_pose: tuple[float, float, float] | None = None  # the host's x, y and sensor axis at the firing


@dataclass
class _Rays:
    directions: np.ndarray  # (n, 3) in the sensor frame (z out of the face)
    theta: np.ndarray  # angle from the axis
    solid_angle: np.ndarray  # per ray
    scatter_share: np.ndarray  # per ray: how many rays' second reflection off a rough surface it carries


def _fan(params: SonarParams) -> _Rays:
    az = np.radians(np.arange(-params.fan_half_width_deg, params.fan_half_width_deg + 1e-9, params.fan_step_deg))
    el = np.radians(np.asarray(params.elevations_deg))
    a, e = np.meshgrid(az, el, indexing="ij")
    a, e = a.ravel(), e.ravel()
    # sensor frame: z forward, x horizontal (azimuth), y vertical (elevation)
    d = np.stack([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)], axis=1)
    step_az = math.radians(params.fan_step_deg)
    steps_el = np.diff(el).mean() if len(el) > 1 else step_az
    middle = np.abs(el).argmin()  # the elevation nearest the horizontal carries its column's scattering
    share = np.where(np.isclose(e, el[middle]), float(len(el)), 0.0)
    return _Rays(d, np.arccos(np.clip(d[:, 2], -1, 1)), np.full(len(a), step_az * steps_el) * np.cos(e), share)


class SonarArray:
    """The ring of transducers on the head, sharing one acoustic world.

    What the compiled kernels read is this object's: :attr:`record` (the kernels'
    ``SONAR_RECORD``, from :attr:`params`), :attr:`tables` (the fan), :attr:`detectors` (one
    range-timer record per mode), :attr:`arena` (the static geometry the rays are cast against,
    ``ray_caster.RAY_GEOM`` rows, from the model) and :attr:`kernel` (the record, the tables and
    the arena with the burst's scratch space, as ``sonar_kernels.Sonar``). The parameters are
    fixed when the array is made (the threshold and the calibration are derived from them):
    setting :attr:`params` afterwards is refused."""

    def __init__(self, model: mujoco.MjModel, params: SonarParams = SonarParams(), seed: int = 0,
                 site_names: tuple[str, ...] = tuple(f"sonar_{n}" for n in range(1, SONAR_COUNT + 1))):
        self.model = model
        self._params = params
        self.rng = np.random.default_rng(seed)
        self.site_ids = [model.site(name).id for name in site_names]
        self.rays = _fan(params)
        self.directivity = _Directivity(params)
        self.tx_weight = self.directivity(self.rays.theta)
        self.geomgroup = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # the arena only
        self.arena = arena_geometry(model, self.geomgroup)  # what the rays are cast against
        self._views: MjViews | None = None  # the bindings' views of one data, made once
        self._views_of = None
        roughness = model.geom_user[:, USER_GEOM_ROUGHNESS].copy() if model.nuser_geom else np.zeros(model.ngeom)
        p = params
        scatter = scatter_pattern(p.second_bounce_rays)
        self.tables = FanTables(self.rays.directions, self.tx_weight, self.rays.solid_angle, self.rays.scatter_share,
                                self.directivity.theta, self.directivity.intensity, scatter, roughness,
                                np.asarray(self.site_ids, dtype=np.int64))
        r = self.record = new_record(SONAR_RECORD)
        r["start_offset_m"], r["max_range_m"] = p.start_offset_m, p.max_range_m
        r["wavelength_m"], r["speed_of_sound_m_s"] = p.wavelength_m, p.speed_of_sound_m_s
        r["diffuse_albedo"], r["specular_reflectivity"] = p.diffuse_albedo, p.specular_reflectivity
        r["transducer_radius_m"], r["fan_step_rad"] = p.transducer_radius_m, math.radians(p.fan_step_deg)
        # a pattern ray stands for 2 pi / n of the hemisphere: a cone of half-angle sqrt(2 / n)
        r["scatter_acceptance_rad"], r["max_time_s"] = math.sqrt(2.0 / max(1, len(scatter))), p.max_time_s
        self.kernel = Sonar(record_array(r), self.tables, BurstScratch.for_fan(len(self.rays.theta), len(scatter),
                                                                 len(self.site_ids), len(self.arena)), self.arena)
        self.detectors = {name: self._detector(mode) for name, mode in MODES.items()}
        self._threshold_value = self._threshold()
        for detector in self.detectors.values():
            detector["threshold"] = self._threshold_value
        self._calibration = {name: self._reference_delay(mode) for name, mode in MODES.items()}
        alone = (self._threshold_value / float(self.gain(np.array([p.gain_ramp_end_s]))[0])) ** 2
        r["second_bounce_floor_intensity"] = p.second_bounce_floor * alone
        self.arrivals_per_ray_and_receiver = 1 + len(scatter)

    @property
    def params(self) -> SonarParams:
        """The sonar's parameters (fixed: the threshold, the calibration and the fan follow from them)."""
        return self._params

    @params.setter
    def params(self, value: SonarParams) -> None:
        raise AttributeError("SonarArray.params is fixed once the sonar is made (its threshold and calibration "
                             "follow from it): make the twin with TwinConfig(sonar=SonarParams(...)) instead")

    def _detector(self, mode: SonarMode) -> np.void:
        """The range timer's record in ``mode`` (its threshold set once the threshold is known)."""
        p, d = self.params, new_record(DETECTOR_RECORD)
        d["listen_from_s"], d["max_time_s"], d["tick_s"] = p.listen_from_s(mode), p.max_time_s, 1.0 / p.range_timer_hz
        d["pulses"], d["frequency_hz"], d["q_cycles"] = mode.pulses, p.frequency_hz, p.q_cycles
        d["gain_start_s"], d["gain_end_s"], d["gain_reference_s"] = (LONG_MODE.blanking_s, p.gain_ramp_end_s,
                                                                     self._gain_reference)
        return d

    # ------------------------------------------------------------------ geometry

    def poses(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Positions (8, 3) and axes (8, 3) of the transducers in the world."""
        pos = data.site_xpos[self.site_ids].copy()
        axes = data.site_xmat[self.site_ids].reshape(-1, 3, 3)[:, :, 2].copy()
        return pos, axes

    def burst(self, data: mujoco.MjData, transmitter: int, fire_time_s: float,
              receivers: np.ndarray | None = None) -> Arrivals:
        """The echoes of one burst of ``transmitter`` at the receivers (default: the whole ring;
        pass those that will be listening to save work)."""
        store = ArrivalStore(len(self.rays.theta) * len(self.site_ids) * self.arrivals_per_ray_and_receiver)
        self.burst_into(store, data, transmitter, fire_time_s, receivers)
        return store.arrivals()

    def views(self, data: mujoco.MjData) -> MjViews:
        """``data`` for the compiled kernels: the bindings' views, made once per data."""
        if self._views is None or self._views_of is not data:
            self._views, self._views_of = mj_views(self.model, data), data
        return self._views

    def burst_into(self, store: ArrivalStore, data: mujoco.MjData, transmitter: int, fire_time_s: float,
                   receivers: np.ndarray | None = None) -> int:
        """:meth:`burst`, appending the arrivals to ``store``; returns how many."""
        rx_index = np.arange(len(self.site_ids), dtype=np.int64) if receivers is None else np.asarray(receivers, dtype=np.int64)
        if not 0 <= transmitter < len(self.site_ids):
            raise ValueError(f"no sonar {transmitter} (0..{len(self.site_ids) - 1})")
        store.reserve(len(self.rays.theta) * len(rx_index) * self.arrivals_per_ray_and_receiver)
        return int(burst_into_store(self.views(data), self.kernel, transmitter, rx_index, fire_time_s, store.arrays))

    # ---------------------------------------------------------------- detection

    @property
    def _gain_reference(self) -> float:
        return 2.0 * self.params.calibration_range_m / self.params.speed_of_sound_m_s

    def gain(self, t_since_init: np.ndarray) -> np.ndarray:
        """Receiver gain (relative): proportional to time after the module's internal blanking,
        1 at the calibration range, constant after the ramp ends (the kernels' receiver_level)."""
        detector = self.detectors["long"]
        return np.array([receiver_level(1.0, float(t), detector) for t in np.atleast_1d(t_since_init)])

    def reference_echo(self) -> Arrivals:
        """The calibration echo: a flat rough (cardboard) wall square on at the calibration range,
        summed over this fan exactly as :meth:`burst` would (the kernels' square_wall_echo)."""
        p = self.params
        dist = p.calibration_range_m / self.rays.directions[:, 2]
        n = len(dist)
        weight = np.zeros(n)
        square_wall_echo(self.kernel, p.calibration_range_m, weight)
        return Arrivals(np.zeros(n, dtype=int), 2 * dist / p.speed_of_sound_m_s, weight, np.zeros(n, dtype=int), 2 * dist)

    def _threshold(self) -> float:
        """The reference echo's level peaks at 1/detection_fraction of the threshold (long mode)."""
        ref = self.reference_echo()
        return self.params.detection_fraction * float(peak_level(ref.time_s, ref.intensity, self.detectors["long"]))

    def _reference_delay(self, mode: SonarMode) -> float:
        reading = self._detect(ArrivalStore.holding(self.reference_echo()), 0, 0.0, mode.name, jitter=False)
        if reading is None:
            raise ValueError(f"sonar parameters cannot detect the calibration echo in {mode.name} mode")
        return reading[0] - 2.0 * self.params.calibration_range_m / self.params.speed_of_sound_m_s

    def _detect(self, store: ArrivalStore, sensor: int, init_time_s: float, mode: str, jitter: bool = True
                ) -> tuple[float, int] | None:
        """First threshold crossing of the summed envelope at ``sensor`` after the blanking:
        (time, the transmitter whose sound dominated), or None (the kernels' detect_at)."""
        t, source = detect_at(store.arrays, sensor, init_time_s, self.detectors[mode])
        if source < 0:
            return None
        if jitter:
            t += self.rng.normal(0.0, self.params.timing_jitter_s)
        return float(t), int(source)

    def reading(self, sensor: int, init_time_s: float, heard: ArrivalStore | Arrivals, mode: str = "long"
                ) -> SonarReading:
        """What the range hardware reports for one firing of ``sensor`` at ``init_time_s``, from
        what it hears (a store, or arrivals): c (t - t_cal)/2, timer-quantised."""
        if mode not in MODES:
            raise ValueError(f"sonar mode must be 'long' or 'short', got {mode!r}")
        store = heard if isinstance(heard, ArrivalStore) else ArrivalStore.holding(heard)
        detection = self._detect(store, sensor, init_time_s, mode)
        if detection is None:
            return SonarReading(sensor, init_time_s, None, None)
        return self._ranged(sensor, init_time_s, *detection, mode)

    def readings(self, windows: list[tuple[int, float]], store: ArrivalStore, mode: str = "long"
                 ) -> list[SonarReading]:
        """:meth:`reading` for each (sensor, INIT time) of ``windows`` from ``store``, in that
        order (their jitter drawn in that order, so the same readings as one call each), with
        the detections made in one compiled call (a round's range timers, as EERUF reads them)."""
        if mode not in MODES:
            raise ValueError(f"sonar mode must be 'long' or 'short', got {mode!r}")
        n = len(windows)
        sensors = np.fromiter((sensor for sensor, _ in windows), dtype=np.int64, count=n)
        inits = np.fromiter((t for _, t in windows), dtype=np.float64, count=n)
        times, sources = np.empty(n), np.empty(n, dtype=np.int64)
        detect_windows(store.arrays, sensors, inits, self.detectors[mode], times, sources)
        heard = sources >= 0
        jitter = iter(self.rng.normal(0.0, self.params.timing_jitter_s, size=int(heard.sum())).tolist())
        out = []
        for (sensor, init), t, source, detected in zip(windows, times.tolist(), sources.tolist(), heard.tolist()):
            if detected:
                out.append(self._ranged(sensor, init, t + next(jitter), int(source), mode))
            else:
                out.append(SonarReading(sensor, init, None, None))
        return out

    def _ranged(self, sensor: int, init_time_s: float, t: float, source: int, mode: str) -> SonarReading:
        """The reading of a threshold crossing at ``t`` (jittered): c (t - t_cal)/2, timer-quantised."""
        ticks = math.floor((t - init_time_s) * self.params.range_timer_hz)  # the range timer's count
        elapsed = ticks / self.params.range_timer_hz - self._calibration[mode]
        return SonarReading(sensor, init_time_s, 0.5 * self.params.speed_of_sound_m_s * elapsed, t, source)

    def minimum_range_m(self, mode: str) -> float:
        """The smallest range the hardware can report: an echo already present as the receiver
        opens is detected at once, at the blanking time."""
        m = MODES[mode]
        return 0.5 * self.params.speed_of_sound_m_s * (self.params.listen_from_s(m) - self._calibration[mode])
