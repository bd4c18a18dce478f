"""What the engine reads of a running simulation, as a :class:`typing.Protocol`.

The rubric's predicates, the first-touch measure and the experts' target points evaluate against
an object with these members; :class:`wallbench.sim.simulation.Simulation` is one. They are
typed here so that the engine, which the simulation is built on, never imports the simulation.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import mujoco

    from wallbench.assets.objects import Geometry

Array = NDArray[np.float64]
Bodies = NDArray[np.int32]


class EntityView(Protocol):
    """One pool object in the compiled model (a :class:`~wallbench.sim.scene.ObjectHandle`)."""

    @property
    def name(self) -> str: ...

    @property
    def kind(self) -> str: ...

    @property
    def geometry(self) -> Geometry: ...

    @property
    def body_id(self) -> int: ...

    @property
    def body_ids(self) -> Bodies:
        """The object's body and, for articulated objects, every body below it."""
        ...

    @property
    def dof_adr(self) -> int: ...


class ArmView(Protocol):
    @property
    def tcp_site(self) -> int: ...


class RobotView(Protocol):
    @property
    def arms(self) -> Mapping[str, ArmView]: ...


class LayoutView(Protocol):
    @property
    def table_top_z(self) -> float: ...


class SimView(Protocol):
    """The simulation of one env as the engine sees it: model and state, this episode's bindings,
    and the contact queries the predicates are written with."""

    @property
    def model(self) -> mujoco.MjModel: ...

    @property
    def data(self) -> mujoco.MjData: ...

    @property
    def anchors(self) -> Mapping[str, Array]:
        """Named world points on the table top."""
        ...

    @property
    def groups(self) -> Mapping[str, Sequence[EntityView]]:
        """This episode's entity groups (possibly empty)."""
        ...

    @property
    def active(self) -> Sequence[EntityView]:
        """The pool objects in play this episode."""
        ...

    @property
    def robot(self) -> RobotView: ...

    @property
    def layout(self) -> LayoutView: ...

    @property
    def robot_body_mask(self) -> NDArray[np.bool_]: ...

    def entity(self, name: str) -> EntityView: ...

    def entities(self, name: str) -> Sequence[EntityView]: ...

    def contact_bodies(self) -> Bodies: ...

    def in_contact(self, bodies_a: Bodies, bodies_b: Bodies) -> bool: ...

    def touches_robot(self, bodies: Bodies) -> bool: ...

    def grasping_side(self, bodies: Bodies) -> str | None: ...

    def finger_forces(self, bodies: Bodies, side: str) -> tuple[Array, Array]: ...

    def supported(self, bodies: Bodies) -> bool: ...

    def tcp_velocity(self, side: str) -> tuple[Array, Array]: ...

    def object_speed(self, handle: EntityView) -> float: ...
