"""Options of a volume run: validation and the resume key."""

from __future__ import annotations

import pytest

from ftrobot import InvalidOptionError
from ftrobot.arm.ik import IKOptions
from ftrobot.workspace.options import RESTART_IK, VolumeOptions


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"samples": 0}, "samples must be positive"),
        ({"restarts": -1}, "restarts must be >= 0"),
        ({"chunk": 0}, "chunk must be positive"),
        ({"k_min": (0.2, float("nan"))}, "K threshold"),
        ({"k_min": (-0.1,)}, "K threshold"),
        ({"gamma": (1.5,)}, "gamma must lie in"),
        ({"task": "orientation"}, "task must be"),
        ({"radius_factor": 0.9}, "radius_factor"),
        ({"k_floor": -1.0}, "k_floor"),
    ],
)
def test_bad_options_raise_with_the_reason(kwargs: dict, message: str) -> None:
    with pytest.raises(InvalidOptionError, match=message):
        VolumeOptions(**kwargs)


def test_key_holds_what_changes_the_samples() -> None:
    """Thresholds and chunking do not change per-sample results; the IK of the restarts does."""
    base = VolumeOptions()
    assert VolumeOptions(k_min=(0.5,), chunk=100, samples=7).key() == base.key()
    assert VolumeOptions(restart_ik=IKOptions()).key() != base.key()
    assert VolumeOptions(wrist_test=False).key() != base.key()
    assert base.key()["restart_ik"]["max_step"] == RESTART_IK.max_step
