"""``ftrobot limits --plot``: the workspace slice coloured by W and FTW membership.

One cheap run of the command (``LIMITS_SMALL``, both tasks) with the study and
the figures it draws caught on their way out, so the test compares what is
drawn with the study the command printed and wrote.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.collections import PathCollection

import ftrobot.failure.limits as limits_module
import ftrobot.plots.limits as plots_module
from ftrobot.failure.limits import MEMBERSHIP, FreshMasks, LimitsStudy, Measured
from ftrobot.plots.limits import SLICE_BOXES, plot_limits_slice

from conftest import LIMITS_SMALL, assert_nontrivial_png, run_cli

SAMPLES = int(LIMITS_SMALL[LIMITS_SMALL.index("--samples") + 1])


class Caught:
    """What the run left: the study, its JSON, and each saved figure's artists by file name."""

    def __init__(self) -> None:
        self.studies: list[LimitsStudy] = []
        self.figures: dict[str, list[list[dict[str, Any]]]] = {}
        self.folder = Path()
        self.json: dict[str, Any] = {}


def _panels(fig: Any) -> list[list[dict[str, Any]]]:
    """Per axes: each scatter's label and drawn points (read before the figure is closed)."""
    return [
        [
            {"label": c.get_label(), "points": np.asarray(c.get_offsets(), float).reshape(-1, 2)}
            for c in ax.collections
            if isinstance(c, PathCollection)
        ]
        for ax in fig.axes
    ]


@pytest.fixture(scope="module")
def caught(tmp_path_factory: pytest.TempPathFactory) -> Caught:
    out = Caught()
    out.folder = tmp_path_factory.mktemp("limits_plot")
    study_fn, save_fn = limits_module.limits_study, plots_module.save

    def study(*args: Any, **kwargs: Any) -> LimitsStudy:
        got = study_fn(*args, **kwargs)
        out.studies.append(got)
        return got

    def save(fig: Any, path: str | Path, **kwargs: Any) -> Path:
        out.figures[Path(path).name] = _panels(fig)
        return save_fn(fig, path, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(limits_module, "limits_study", study)
        mp.setattr(plots_module, "save", save)
        code, _, stderr = run_cli(
            [
                "limits",
                "robot1",
                *LIMITS_SMALL,
                "--plot",
                str(out.folder),
                "--json",
                str(out.folder / "r.json"),
                "--store",
                str(out.folder / "store"),
            ]
        )
    assert code == 0, stderr
    out.json = json.loads((out.folder / "r.json").read_text())
    return out


def _masks(caught: Caught, task: str) -> FreshMasks:
    (study,) = caught.studies
    result = study.tasks[task]
    assert result is not None and result.masks is not None
    return result.masks


def test_both_pictures_are_written(caught: Caught) -> None:
    for name in ("robot1_limits_tradeoff.png", "robot1_limits_slice.png"):
        assert_nontrivial_png(caught.folder / name)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_masks_hold_the_counts_the_study_wrote(caught: Caught, task: str) -> None:
    masks = _masks(caught, task)
    written = caught.json["tasks"][task]
    for box in ("physical", "optimised"):
        w = getattr(masks, f"w_{box}")
        ftw = getattr(masks, f"ftw_{box}")
        assert w.shape == ftw.shape == (SAMPLES,)
        assert not np.any(ftw & ~w)  # FTW(B) lies in W(B)
        assert int(w.sum()) == written[box]["W"]["count"]
        assert int(ftw.sum()) == written[box]["FTW"]["count"]
    # B* lies in the physical limits, so W(B*) does too
    assert not np.any(masks.w_optimised & ~masks.w_physical)
    radii = np.linalg.norm(masks.positions, axis=1)
    assert masks.positions.shape == (SAMPLES, 3) and radii.max() <= masks.radius


def _class_counts(written: dict[str, Any], box: str) -> list[int]:
    """Samples outside W, in W only and in FTW, from the JSON's counts."""
    w, ftw = written[box]["W"]["count"], written[box]["FTW"]["count"]
    return [SAMPLES - w, w - ftw, ftw]


def test_the_slice_draws_the_slab_by_class_with_the_study_counts(caught: Caught) -> None:
    panels = caught.figures["robot1_limits_slice.png"]
    tasks = [t for t in ("position", "pose") if caught.json["tasks"][t] is not None]
    assert len(panels) == 2 * len(tasks)  # a row a task, physical limits then B*
    for row, task in enumerate(tasks):
        masks = _masks(caught, task)
        inside = np.abs(masks.positions[:, 1]) <= 0.1 * masks.r_max
        assert 0 < inside.sum() < SAMPLES
        for col, (box, _) in enumerate(SLICE_BOXES):
            scatters = panels[2 * row + col]
            assert len(scatters) == len(MEMBERSHIP)
            counts = _class_counts(caught.json["tasks"][task], box)
            w, ftw = getattr(masks, f"w_{box}"), getattr(masks, f"ftw_{box}")
            want = [~w, w & ~ftw, ftw]
            for drawn, total, mask in zip(scatters, counts, want, strict=True):
                in_slab, in_all = (
                    int(n.replace(",", "")) for n in re.findall(r"[\d,]+(?= in)", drawn["label"])
                )
                assert in_all == total
                keep = inside & mask
                assert in_slab == len(drawn["points"]) == int(keep.sum())
                got = drawn["points"][np.lexsort(drawn["points"].T)]
                xz = masks.positions[keep][:, [0, 2]]
                assert np.allclose(got, xz[np.lexsort(xz.T)])


def test_a_slab_through_everything_draws_every_sample(caught: Caught, tmp_path: Path) -> None:
    (study,) = caught.studies
    with pytest.MonkeyPatch.context() as mp:
        seen: list[list[list[dict[str, Any]]]] = []
        save_fn = plots_module.save

        def save(fig: Any, path: str | Path, **kwargs: Any) -> Path:
            seen.append(_panels(fig))
            return save_fn(fig, path, **kwargs)

        mp.setattr(plots_module, "save", save)
        radius = _masks(caught, "pose").radius
        plot_limits_slice(study, tmp_path / "all.png", thickness=2.0 * radius + 1e-9)
    (panels,) = seen
    for k, task in enumerate(("position", "pose")):
        for col, (box, _) in enumerate(SLICE_BOXES):
            drawn = [len(s["points"]) for s in panels[2 * k + col]]
            assert drawn == _class_counts(caught.json["tasks"][task], box)
    assert_nontrivial_png(tmp_path / "all.png")


def test_classes_refuse_another_box(caught: Caught) -> None:
    with pytest.raises(ValueError, match="physical"):
        _masks(caught, "pose").classes("design")


def _numbers(data: Any) -> Any:
    """A JSON without its wall times."""
    if isinstance(data, dict):
        return {k: _numbers(v) for k, v in data.items() if k != "seconds"}
    if isinstance(data, list):
        return [_numbers(x) for x in data]
    return data


def _resume(caught: Caught, store: Path, folder: Path) -> tuple[int, str, LimitsStudy | None]:
    """``--resume`` of ``store`` with ``--plot folder``: exit status, stderr and the study."""
    got: list[LimitsStudy] = []
    study_fn = limits_module.limits_study

    def study(*args: Any, **kwargs: Any) -> LimitsStudy:
        got.append(study_fn(*args, **kwargs))
        return got[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(limits_module, "limits_study", study)
        code, _, stderr = run_cli(
            [
                *("limits", "robot1", *LIMITS_SMALL, "--store", str(store), "--resume"),
                *("--plot", str(folder), "--json", str(folder / "r.json")),
            ]
        )
    return code, stderr, got[0] if got else None


def _rewrite_measures(store: Path, change: Any) -> None:
    """Each task's measure unit rewritten with ``change(arrays)`` (its parameters' hash kept)."""
    for task in ("position", "pose"):
        path = store / "units" / f"{task}-measure.npz"
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        change(arrays)
        np.savez(path, **arrays)


def test_a_resumed_store_gives_the_same_masks(caught: Caught, tmp_path: Path) -> None:
    store = tmp_path / "store"
    shutil.copytree(caught.folder / "store", store)
    code, stderr, study = _resume(caught, store, tmp_path)
    assert code == 0, stderr
    assert study is not None
    for task in ("position", "pose"):
        before, after = _masks(caught, task), study.tasks[task]
        assert after is not None and after.masks is not None
        for name in ("w_physical", "ftw_physical", "w_optimised", "ftw_optimised", "positions"):
            assert np.array_equal(getattr(after.masks, name), getattr(before, name))
    assert_nontrivial_png(tmp_path / "robot1_limits_slice.png")


def test_units_saved_without_masks_resume_without_the_slice(caught: Caught, tmp_path: Path) -> None:
    store = tmp_path / "store"
    shutil.copytree(caught.folder / "store", store)
    _rewrite_measures(store, lambda a: a.pop("masks"))
    code, stderr, study = _resume(caught, store, tmp_path)
    assert code == 0, stderr
    assert study is not None and all(r is None or r.masks is None for r in study.tasks.values())
    assert (tmp_path / "robot1_limits_tradeoff.png").is_file()
    assert not (tmp_path / "robot1_limits_slice.png").exists()
    resumed = json.loads((tmp_path / "r.json").read_text())
    assert _numbers(resumed) == _numbers(caught.json)


def test_masks_that_do_not_hold_the_counts_are_refused(caught: Caught, tmp_path: Path) -> None:
    store = tmp_path / "store"
    shutil.copytree(caught.folder / "store", store)

    def flip(arrays: dict[str, np.ndarray]) -> None:
        arrays["masks"][0, 0] = ~arrays["masks"][0, 0]

    _rewrite_measures(store, flip)
    code, stderr, _ = _resume(caught, store, tmp_path)
    assert code != 0
    assert "do not hold its counts" in stderr and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.json").exists()


def test_the_report_says_when_the_physical_limits_keep_no_ftw(caught: Caught) -> None:
    (study,) = caught.studies
    result = study.tasks["position"]
    assert result is not None
    o = result.optimised
    none = dataclasses.replace(o.ftw, count=0)
    some = dataclasses.replace(o.ftw, count=max(o.ftw.count, 1))
    for physical, optimised, text in (
        (none, some, "the physical limits keep no FTW"),
        (none, none, "neither keeps any FTW"),
    ):
        lines = dataclasses.replace(
            result, physical=Measured(o.w, physical), optimised=Measured(o.w, optimised)
        ).lines()
        (line,) = [x for x in lines if "optimised B*" in x]
        assert text in line and "inf" not in line
    ratio = some.percent / dataclasses.replace(o.ftw, count=2 * some.count).percent
    half = dataclasses.replace(
        result,
        optimised=Measured(o.w, some),
        physical=Measured(o.w, dataclasses.replace(o.ftw, count=2 * some.count)),
    )
    assert f"{ratio:.2f} x the physical FTW" in "\n".join(half.lines())
