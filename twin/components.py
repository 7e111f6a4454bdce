"""Components: the parts a twin is assembled from, in dm_control composer's manner.

A twin is built from the list ``TwinConfig.components`` names (its built-in parts,
twin/parts.py, then the user's ``TwinConfig.extra_components``): each entry is a factory,
called with no arguments for every twin made, that gives a :class:`Component`. The twin then,
in the list's order, declares the topics the component publishes on its bus
(twin/events.py) and binds it (:meth:`Component.bind`) to the :class:`Assembly`: the physics'
model and data, the parameters, the configuration, the clock, the bus and the parts bound
before it.

The protocol is the few hooks the twin's components need, no more:

``name``
    Unique in the twin; the component's scheduled events are called ``<name>.<what>``.
``publishes``
    The topics it publishes (declared on the bus before any component is bound to it, so a
    recorder or a later component finds them).
``schedules``
    What its scheduled events are (``what`` of ``<name>.<what>``): the scheduler owns time, a
    component is called at its own times (:meth:`Assembly.every`, :meth:`Assembly.at`), as an
    observable with an update interval in composer is.
``record``
    Its compiled record (``controllers.compiled.new_record``) where it has one, the one the
    compiled loop reads (twin/inner_loop.py); None otherwise.
``bind(assembly)``
    Called once, after the physics, the clock and the bus exist; reads what it needs and
    schedules its events.

There are no per-step hooks (composer's ``before_step``, ``after_substep``): what runs every
physics step or chip sample (the chips, the motors, the encoders, the bumpers, the odometry's
interrupt, the sonar's bursts) runs in the compiled loop over the built-in parts' records, and
a Python hook every 1.024 ms would cost more than the step. Nor is there an
``initialize_episode``: a twin runs one episode (the SI API's and the environments' ``reset``
make a new twin).

:class:`PeriodicSensor` is the observable: a sensor sampled every ``period_s``, each sample
published on its topic (and recorded, where the topic names a ``series``).
"""

from __future__ import annotations

import abc
import zlib
from typing import TYPE_CHECKING, Callable

import mujoco
import numpy as np

from model.params import RobotParams
from model.scene import Scene
from twin.events import EventBus, Topic
from twin.scheduler import Callback, Scheduler

if TYPE_CHECKING:
    from twin.runtime import TwinConfig

ComponentFactory = Callable[[], "Component"]  # an entry of TwinConfig.components: a class or a partial
NOISE_SEEDS = 4  # the built-in sensors' noise seeds drawn from the run's seed (the magnetometer's, the sonar's)


class Component:
    """The base of a twin's components: the protocol's hooks with their defaults.

    Attributes
    ----------
    name : str
        Unique in the twin; its events are called ``<name>.<what>``.
    publishes : tuple of Topic
        The topics it publishes on the twin's bus.
    schedules : tuple of str
        What its scheduled events are.
    record : numpy.void or None
        Its compiled record, where it has one.
    """

    name: str = ""
    publishes: tuple[Topic, ...] = ()
    schedules: tuple[str, ...] = ()
    record: np.void | None = None

    def bind(self, assembly: "Assembly") -> None:
        """Take what the component needs from ``assembly`` (the physics, the parameters, the
        configuration, the bus's channels, the parts bound before it) and schedule its events.

        Parameters
        ----------
        assembly : Assembly
            The twin being built.
        """


class Part(Component):
    """A built-in part: a plain object (a chip, a motor model, a sensor, the host) made by a
    function of the assembly, its record the object's own ``record`` where it has one.

    Parameters
    ----------
    name : str
        The part's name (the other parts ask the assembly for it by this name).
    build : callable
        ``build(assembly)`` makes the object.
    publishes, schedules : tuple
        As :class:`Component`'s: the topics the object publishes and the events it schedules
        itself (``<name>.<what>``).
    """

    def __init__(self, name: str, build: Callable[["Assembly"], object], publishes: tuple[Topic, ...] = (),
                 schedules: tuple[str, ...] = ()):
        self.name, self._build = name, build
        self.publishes, self.schedules = publishes, schedules
        self.part: object = None

    def bind(self, assembly: "Assembly") -> None:
        self.part = self._build(assembly)
        self.record = getattr(self.part, "record", None)


class Assembly:
    """What a component binds to: the twin being built.

    Parameters
    ----------
    scene : Scene
        The compiled scene (its ``model``, arena and floor).
    data : mujoco.MjData
        The physics' state.
    params : RobotParams
        The robot's parameters.
    config : TwinConfig
        The twin's configuration (its seed already set).
    scheduler : Scheduler
        The twin's clock.
    bus : EventBus
        The twin's topics.

    Attributes
    ----------
    model : mujoco.MjModel
        The physics' model.
    noise_seeds : numpy.ndarray
        NOISE_SEEDS words from the run's seed, ``SeedSequence(seed).generate_state(4)``: the
        built-in sensors' (the magnetometer's the first, the sonar's the second).
    """

    def __init__(self, scene: Scene, data: mujoco.MjData, params: RobotParams, config: "TwinConfig",
                 scheduler: Scheduler, bus: EventBus):
        self.scene, self.model, self.data = scene, scene.model, data
        self.params, self.config = params, config
        self.scheduler, self.bus = scheduler, bus
        self.noise_seeds = np.random.SeedSequence(config.seed).generate_state(NOISE_SEEDS)
        self.components: dict[str, Component] = {}

    def __getitem__(self, name: str) -> object:
        """The part of that name bound before (a :class:`Part`'s object, or the component)."""
        if name not in self.components:
            raise KeyError(f"no component {name!r} bound before this one; bound: {', '.join(self.components)}")
        component = self.components[name]
        return component.part if isinstance(component, Part) else component

    def add(self, factory: ComponentFactory) -> Component:
        """Make a component from its factory, declare its topics and bind it; a factory that
        gives no :class:`Component`, or one without a name or with a name taken, is refused."""
        component = factory()
        if not isinstance(component, Component):
            raise TypeError(f"a twin's component factory must give a twin.components.Component, "
                            f"{factory!r} gave {component!r}")
        name = component.name
        if not (isinstance(name, str) and name):
            raise ValueError(f"the component {component!r} has no name")
        if name in self.components:
            raise ValueError(f"the twin already has a component called {name!r}: give the second one another name")
        for topic in component.publishes:
            self.bus.declare(topic)
        self.components[name] = component
        component.bind(self)
        return component

    def rng(self, component: Component) -> np.random.Generator:
        """A noise generator of the component's own, from the run's seed and the component's name:
        the same seed, the same numbers; the built-ins' seeds (:attr:`noise_seeds`) untouched."""
        key = zlib.crc32(component.name.encode())
        return np.random.default_rng(np.random.SeedSequence(self.config.seed, spawn_key=(key,)))

    def _event_name(self, component: Component, what: str) -> str:
        if what not in component.schedules:
            raise ValueError(f"component {component.name!r} schedules {what!r} but declares only "
                             f"{component.schedules!r} (its `schedules`)")
        return f"{component.name}.{what}"

    def every(self, component: Component, what: str, period_s: float, callback: Callback, phase_s: float = 0.0,
              observer: bool = False):
        """Have the clock call ``callback(t)`` at ``phase_s + k period_s`` (k = 0, 1, ...) as the
        event ``<component>.<what>``; ``observer`` as :meth:`Scheduler.every`'s (a component
        that only watches never decides when a run ends). Returns the event."""
        return self.scheduler.every(period_s, callback, self._event_name(component, what), phase_s=phase_s,
                                    observer=observer)

    def at(self, component: Component, what: str, time_s: float, callback: Callback):
        """Have the clock call ``callback(t)`` once at ``time_s`` as ``<component>.<what>``."""
        return self.scheduler.at(time_s, callback, self._event_name(component, what))


class PeriodicSensor(Component, abc.ABC):
    """A sensor sampled at its own update interval, each sample published on its topic.

    A subclass reads the physics in :meth:`sample` (its values in the order of its topic's
    ``fields``); a topic with a ``series`` has the recorder log it.

    Parameters
    ----------
    name : str
        The component's name.
    topic : Topic
        What it publishes.
    period_s : float
        The update interval (s): samples at ``phase_s + k period_s``, each at the physics step
        nearest it (the scheduler's rule).
    phase_s : float
        The first sample's time (s).
    observer : bool
        True (the default) for a sensor that only feeds the bus (a recording, an experimenter's
        count): a condition ending a ``run_until`` is never judged at its times, so adding it
        changes no run. False where a listener acts on the twin.
    """

    schedules = ("sample",)

    def __init__(self, name: str, topic: Topic, period_s: float, phase_s: float = 0.0, observer: bool = True):
        self.name, self.topic = name, topic
        self.period_s, self.phase_s, self.observer = period_s, phase_s, observer
        self.publishes = (topic,)

    def bind(self, assembly: Assembly) -> None:
        channel = assembly.bus[self.topic]
        assembly.every(self, "sample", self.period_s, lambda t: channel.publish(*self.sample(t)),
                       phase_s=self.phase_s, observer=self.observer)

    @abc.abstractmethod
    def sample(self, t: float) -> tuple:
        """The sensor's values at simulated time ``t`` (s), in the order of its topic's fields
        (a subclass must say what it samples: one without ``sample`` cannot be made)."""
