"""A thin helper over ``mujoco.MjSpec`` that places bodies by world points.

Every body frame of the UMLM scene is parallel to the world at the initial configuration, with
its origin on its joint, so an element's local coordinates are its world point minus the body's
origin: :class:`SpecBuilder` keeps each body's origin and its class for the elements below it
(MJCF's ``childclass``), so that the robot and the scene around it are written in world points.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from umlm_ros.model.planar import FloatArray
from umlm_ros.sim.assembly import Assembly
from umlm_ros.sim.scene_options import SceneOptions

WORLD = "world"
"""The name the builder gives the world body (MuJoCo's own name for body 0)."""

JOINT_TYPES = {
    "hinge": mujoco.mjtJoint.mjJNT_HINGE,
    "slide": mujoco.mjtJoint.mjJNT_SLIDE,
}


class SpecBuilder:
    """Adds bodies, joints, geoms and sites to ``spec`` at world points.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model being built.
    assembly : Assembly
        Every joint position at the initial configuration (world points, m).
    options : SceneOptions
        The simulator's settings.

    Notes
    -----
    ``notes`` collects the modelling choices in the order they are made; the composer writes
    them into the MJCF's header comment (``MjSpec.comment``): the XML writer keeps no comment
    on an element.
    """

    def __init__(self, spec: mujoco.MjSpec, assembly: Assembly, options: SceneOptions) -> None:
        self.spec = spec
        self.assembly = assembly
        self.options = options
        self.notes: list[str] = []
        self._bodies: dict[str, mujoco.MjsBody] = {WORLD: spec.worldbody}
        self._origins: dict[str, FloatArray] = {WORLD: np.zeros(3)}
        self._classes: dict[str, mujoco.MjsDefault] = {WORLD: spec.default}

    # ------------------------------------------------------------------ lookups
    def default(self, name: str | None, body: str) -> mujoco.MjsDefault:
        """Default class ``name``, or (None) the class elements of ``body`` inherit."""
        if name is None:
            return self._classes[body]
        found = self.spec.find_default(name)
        if found is None:
            raise KeyError(f"no default class {name!r}")
        return found

    def local(self, body: str, point: FloatArray | Sequence[float]) -> FloatArray:
        """``point`` (world, m) in the frame of ``body`` (parallel to the world)."""
        return np.asarray(point, dtype=float) - self._origins[body]

    # ------------------------------------------------------------------ elements
    def note(self, text: str) -> None:
        """Record a modelling choice for the MJCF's header comment."""
        self.notes.append(text)

    def body(
        self, parent: str, name: str, origin: FloatArray | Sequence[float],
        childclass: str | None = None, **attrs: object,
    ) -> mujoco.MjsBody:
        """Add body ``name`` to ``parent`` with its origin at the world point ``origin``."""
        origin = np.asarray(origin, dtype=float)
        body = self._bodies[parent].add_body(name=name, pos=origin - self._origins[parent],
                                             **attrs)
        if childclass is not None:
            body.childclass = childclass
        self._bodies[name] = body
        self._origins[name] = origin
        self._classes[name] = self.default(childclass, parent)
        return body

    def geom(self, body: str, cls: str | None = None, **attrs: object) -> mujoco.MjsGeom:
        """Add a geom to ``body`` from class ``cls`` (default: the body's inherited class)."""
        return self._bodies[body].add_geom(default=self.default(cls, body), **attrs)

    def bar(
        self, body: str, start: FloatArray, end: FloatArray, mass: float, cls: str = "bar",
        name: str | None = None,
    ) -> mujoco.MjsGeom:
        """Add a capsule of class ``cls`` from ``start`` to ``end`` (world points, m)."""
        attrs: dict[str, object] = {
            "fromto": np.concatenate([self.local(body, start), self.local(body, end)]),
            "mass": float(mass),
        }
        if name:
            attrs["name"] = name
        return self.geom(body, cls, **attrs)

    def site(self, body: str, name: str, point: FloatArray) -> mujoco.MjsSite:
        """Add a loop-closure site (class ``loop``) at the world point ``point``."""
        return self._bodies[body].add_site(default=self.default("loop", body), name=name,
                                           pos=self.local(body, point))

    def joint(
        self, body: str, name: str, axis: FloatArray | Sequence[float], ref: float = 0.0,
        kind: str = "hinge", cls: str | None = None, **attrs: object,
    ) -> mujoco.MjsJoint:
        """Add a hinge or slide on the origin of ``body``; ``ref`` is its initial value."""
        joint = self._bodies[body].add_joint(
            default=self.default(cls, body), name=name, type=JOINT_TYPES[kind],
            axis=np.asarray(axis, dtype=float), ref=float(ref),
        )
        for key, value in attrs.items():
            setattr(joint, key, value)
        return joint

    def free_joint(self, body: str, name: str) -> mujoco.MjsJoint:
        """Add a free joint (MJCF ``freejoint``) to ``body``."""
        return self._bodies[body].add_freejoint(name=name)
