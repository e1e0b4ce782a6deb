"""Per-Context scratch Contexts: where a block evaluates its model plant.

A block that computes with a model of the robot (a ``MultibodyPlant`` of its own, or a
small diagram with a ``SceneGraph`` for distance queries) needs a Context of that model to
set positions in. Kept as a member of the block, one such Context would be shared by every
Context of the block's diagram: two simulations side by side, a sweep worker and an
analysis evaluating the block at many states would write into the same object. Drake's
own controllers keep it in a cache entry instead (``InverseDynamics`` allocates its plant
Context there); :func:`declare_scratch` does the same from Python: each Context of the
block allocates its own copy of a prototype, ``Context.Clone()`` of the diagram copies it,
and nothing is shared.

The entry has no prerequisites and is never evaluated: it is storage, not a computed
value, so a block must set every quantity it reads (positions, velocities) before reading
(which the blocks here do: each evaluation sets the state it computes at).
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer

__all__ = ["declare_scratch", "declare_workspace"]


def _storage_only(context, value):
    """The entry is storage: evaluating it leaves it as it is."""


def declare_scratch(system, prototype, description: str = "scratch model context"):
    """Declare on ``system`` a cache entry holding a copy of ``prototype`` (a Context of the
    block's model: a plant's or a diagram's) per Context of ``system``; returns
    ``scratch(context)``, which gives the copy belonging to ``context`` (the block's own
    Context) to set and read."""
    if not hasattr(prototype, "Clone"):
        raise TypeError(f"prototype: expected a Drake Context, got {prototype!r}")
    return declare_workspace(system, prototype.Clone, description)


def declare_workspace(system, make, description: str = "scratch workspace"):
    """Declare on ``system`` a cache entry holding an object ``make()`` allocates per
    Context of ``system`` (a workspace the block overwrites before reading: a tuple of
    Contexts of its model, a ``MultibodyForces``, ...); ``Context.Clone()`` deep-copies it
    (a Drake Context deep-copies as its ``Clone()``). Returns ``workspace(context)`` giving
    the object belonging to ``context``. One entry for several pieces costs one lookup
    (about 2 µs from Python) per evaluation instead of one per piece."""
    if not callable(make):
        raise TypeError(f"make: expected a callable returning the workspace, got {make!r}")
    entry = system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(make()),
                                     calc=_storage_only),
        prerequisites_of_calc={system.nothing_ticket()})

    def workspace(context):
        return entry.get_mutable_cache_entry_value(context).GetMutableValueOrThrow()

    return workspace


class ModelLaw:
    """Public access to a controller block's model and law, for inspection and timing (the
    bench's per-sample costs): mixed into blocks that keep their model plant in
    ``_plant``, its per-Context scratch in ``_scratch`` (a :func:`declare_workspace` whose
    first item is the model's Context) and their law in ``_law(context)``."""

    @property
    def model_plant(self):
        """The block's model of the arm (a ``MultibodyPlant`` of the block's scalar type)."""
        return self._plant

    def model_context(self, context):
        """The block's scratch Context of its model for ``context`` (the block's own)."""
        return self._scratch(context)[0]

    def model_contexts(self, context) -> tuple:
        """All the block's scratch Contexts of its model for ``context`` (the block's own),
        a tuple whose first item is :meth:`model_context`; blocks that evaluate their model
        at a second state (the adaptive law in hand coordinates: at ``x_p`` and at the
        reference's ``x_r``) hold one more. Each Context of the block has its own."""
        return tuple(self._scratch(context))

    def evaluate_law(self, context):
        """One evaluation of the law at ``context`` (what the block's outputs hold);
        nothing in ``context`` changes but the scratch."""
        return self._law(context)
