"""The bounding gait cycle: its phases, transitions and waypoints, named once (CONVENTIONS §3).

Cycle from the top of the extended flight to the next one::

    1b -> 1b2 -> 2 -> 23 -> 3 -> 34 -> 4 -> 41a -> 1a -> 1a1b

``1b`` descending extended flight, ``2`` front stance, ``3`` gathered flight, ``4`` rear
stance, ``1a`` ascending extended flight; ``1b2`` front touchdown, ``23`` front lift-off,
``34`` rear touchdown, ``41a`` rear lift-off, ``1a1b`` mid-flight (the apex).

The *waypoints* of the decision vector (§3.2.3) are the configurations at which each phase
starts, so they carry the phase labels: ``1b`` the apex, ``2`` front touchdown, ``3`` front
lift-off, ``4`` rear touchdown, ``1a`` rear lift-off.

A phase's *kind* is the dynamical system it runs on: ``flight``, ``front_stance`` or
``rear_stance`` (:data:`pinospine.phases.PHASES`).
"""

from __future__ import annotations

PHASE_LABELS = ("1b", "2", "3", "4", "1a")
TRANSITION_LABELS = ("1b2", "23", "34", "41a", "1a1b")
WAYPOINTS = PHASE_LABELS  # the waypoint a phase starts at carries the phase's label

PHASE_KIND = {"1b": "flight", "2": "front_stance", "3": "flight", "4": "rear_stance", "1a": "flight"}
STANCE_LABELS = ("2", "4")
STANCE_FOOT = {"2": "front", "4": "rear"}  # the foot pinned in each stance phase
# the foot each transition acts through (None: mid-flight, joint impulses only)
TRANSITION_FOOT = {"1b2": "front", "23": "front", "34": "rear", "41a": "rear", "1a1b": None}
# (phase before, phase after) of each transition
TRANSITION_PHASES = {"1b2": ("1b", "2"), "23": ("2", "3"), "34": ("3", "4"), "41a": ("4", "1a"),
                     "1a1b": ("1a", "1b")}
TOUCHDOWNS = ("1b2", "34")
LIFTOFFS = ("23", "41a")
# the foot that touches down at the end of a flight phase (it may touch the ground only at its
# last sample)
TOUCHING_DOWN = {"1b": "front", "3": "rear"}
# the foot that left the ground at a flight's start (it is on the ground at the first sample)
LIFTED_OFF = {"3": "front", "1a": "rear"}

__all__ = ["LIFTED_OFF", "LIFTOFFS", "PHASE_KIND", "PHASE_LABELS", "STANCE_FOOT", "STANCE_LABELS", "TOUCHDOWNS",
           "TOUCHING_DOWN", "TRANSITION_FOOT", "TRANSITION_LABELS", "TRANSITION_PHASES", "WAYPOINTS"]
