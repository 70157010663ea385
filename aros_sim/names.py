"""Names that tests, tools and users rely on: joints, actuators, sites and bodies of ARoS.

These are a contract (see the model issue): extend, never rename.
"""

from __future__ import annotations

SIDES = ("right", "left")
N_ARM_JOINTS = 7
FINGERS = (1, 2, 3)


def arm_joints(side: str) -> tuple[str, ...]:
    """``right_j1`` ... ``right_j7`` (or ``left_``)."""
    return tuple(f"{side}_j{i}" for i in range(1, N_ARM_JOINTS + 1))


def arm_links(side: str) -> tuple[str, ...]:
    """Bodies of links 1-7: ``right_link1`` ... ``right_link7``."""
    return tuple(f"{side}_link{i}" for i in range(1, N_ARM_JOINTS + 1))


def parked_links(side: str) -> tuple[str, ...]:
    """The links of an arm parked at its side (home) that stand out of the torso's outline,
    the upper arm and the forearm: what the other arm's plans must keep clear of."""
    return (f"{side}_link3", f"{side}_link5")


def spread_joints(side: str) -> tuple[str, ...]:
    """Spread joints of fingers 1 and 2."""
    return (f"{side}_f1_spread", f"{side}_f2_spread")


def fingers(side: str) -> tuple[tuple[str, str, str], ...]:
    """Per finger: its proximal joint, distal joint and fingertip site."""
    return tuple((f"{side}_f{k}_prox", f"{side}_f{k}_dist", f"{side}_f{k}_tip")
                 for k in FINGERS)


def hand_joints(side: str) -> tuple[str, ...]:
    """Spread joints of fingers 1 and 2, then proximal and distal joints of each finger."""
    return (
        *spread_joints(side),
        *(f"{side}_f{k}_{part}" for k in FINGERS for part in ("prox", "dist")),
    )


def arm_actuators(side: str) -> tuple[str, ...]:
    return arm_joints(side)


def hand_actuators(side: str) -> tuple[str, ...]:
    return (f"{side}_spread", *(f"{side}_f{k}" for k in FINGERS))


def actuators(side: str) -> tuple[str, ...]:
    """The 11 actuators of one side: 7 arm torque motors, spread, three finger flexions."""
    return arm_actuators(side) + hand_actuators(side)


def arm_sites(side: str) -> tuple[str, ...]:
    """Origins of DH frames 1, 3, 5 and 7."""
    return tuple(f"{side}_{s}" for s in ("shoulder", "elbow", "wrist", "palm"))


def fingertip_sites(side: str) -> tuple[str, ...]:
    return tuple(f"{side}_f{k}_tip" for k in FINGERS)


def hand_body(side: str) -> str:
    return f"{side}_hand"


ROOT_BODY = "aros"
HOME_KEY = "home"
CAMERAS = ("front", "front_left", "side", "top", "head_left", "head_right")
OBJECT_BODIES = (
    "wheel1", "wheel2", "nut1", "nut2",
    "blue_column", "red_column", "green_column", "magenta_column",
)
SLOTS = (
    "wheel1_slot", "nut1_slot", "wheel2_slot", "nut2_slot",
    "red_column_slot", "green_column_slot", "magenta_column_slot",
)
HUMAN_HAND = "human_hand"
HUMAN_HOLD = "human_hold"
