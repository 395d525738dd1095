"""Tests of ftrobot.studies.tool_offset_report: the study as CSV, JSON and text."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from ftrobot.studies.tool_offset import ToolOffsetStudy, tool_offset_study
from ftrobot.studies.tool_offset_report import CSV_COLUMNS, format_tool_offset_trend, rows


@pytest.fixture(scope="module")
def study() -> ToolOffsetStudy:
    return tool_offset_study((0.0, 0.5), samples=200, seed=1, starts=1, maxiter=60)


def test_csv_rows_follow_the_study(study: ToolOffsetStudy) -> None:
    records = list(csv.DictReader(io.StringIO(study.to_csv())))
    assert len(records) == 4 and tuple(records[0]) == CSV_COLUMNS
    assert [r["task"] for r in records] == ["pose", "position", "pose", "position"]
    flat = rows(study)
    assert flat == study.rows()
    last = study.points[-1].position
    assert flat[3]["best_k"] == last.best_k and flat[3]["k_median"] == last.k.median
    assert flat[3]["best_q1_deg"] == math.degrees(last.best_q[0])
    assert float(records[3]["best_k"]) == last.best_k  # the CSV keeps every digit


def test_json_and_text(study: ToolOffsetStudy) -> None:
    data = json.loads(json.dumps(study.to_dict()))
    assert data["samples"] == 200 and len(data["rows"]) == 4
    table = study.format()
    assert "K max" in table and len(table.splitlines()) == 2 + 4
    trend = format_tool_offset_trend(study)
    assert "PA-10-like arm against the tool offset" in trend
    assert len(trend.splitlines()) == 2 + 2
    assert f"{study.points[1].position.best_k:.4f}" in trend.splitlines()[-1]
