"""A sweep's journal: STEM.cells.jsonl, one JSON line per finished cell, written as it finishes.

Its first line holds what a cell's numbers depend on (the scenario and its text, the overrides,
the push duration, the search's settings, the steps, the run limit, and a digest of walksim's own
code and shipped models, so that cells of two versions of the controller never mix); ``--resume`` refuses a
journal written with other ones, reads the finished cells and skips them. Each line is flushed
and synced when written, so an interrupt or a kill loses at most the cell being written, whose
half line is ignored on reading.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

from .. import resources
from ..errors import ScenarioError
from ..result import json_safe

VERSION = 1


def journal_path(stem: str) -> str:
    return f"{stem}.cells.jsonl"


def code_digest() -> str:
    """sha256 of walksim's Python sources and shipped model files (paths and contents)."""
    digest = hashlib.sha256()
    for root in (Path(__file__).resolve().parents[1], Path(resources.models_dir())):
        for f in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
            if f.suffix == ".py" or root.name != "walksim":
                digest.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes())
    return digest.hexdigest()


def settings(path: str, overrides: list[str], duration: float, resolution: float, scan: float, max_impulse: float,
             steps: list[int], seconds: float | None, search: str, grid_from: float | None = None) -> dict:
    """What a cell's numbers depend on (its grid coordinates aside)."""
    text = Path(path).read_bytes()
    return {"walksim_sweep": VERSION, "scenario": os.path.abspath(path), "scenario_sha256": hashlib.sha256(text).hexdigest(),
            "overrides": list(overrides), "duration": duration, "resolution": resolution, "scan": scan,
            "max_impulse": max_impulse, "steps": list(steps), "timeout": seconds, "search": search, "grid_from": grid_from,
            "code_sha256": code_digest()}


class Journal:
    """Appends finished cells (dicts) to the journal at ``path``; ``resume``: keeps the cells
    already there (``finished``, by key), else starts it afresh."""

    def __init__(self, path: str, head: dict, resume: bool):
        self.path = path
        self.finished: dict[tuple, dict] = {}
        if resume and os.path.exists(path):
            self.finished = self._read(head)
            self._file = open(path, "a")
            if self._file.tell() and not open(path).read().endswith("\n"):  # a half line: end it
                self._file.write("\n")
        else:
            self._file = open(path, "w")
            self._write(head)

    def _read(self, head: dict) -> dict[tuple, dict]:
        with open(self.path) as f:
            lines = f.read().splitlines()
        try:
            first = json.loads(lines[0]) if lines else None
        except json.JSONDecodeError:
            first = None
        if not isinstance(first, dict) or first.get("walksim_sweep") != VERSION:
            raise ScenarioError(f"--resume: {self.path} is not a walksim sweep journal (drop --resume to start over)")
        for key in head:
            if first.get(key) != head[key]:
                raise ScenarioError(f"--resume: {self.path}: {key} was {first.get(key)!r}, this sweep has {head[key]!r} "
                                    "(valid: the same as the interrupted sweep; drop --resume to start over)")
        cells = {}
        for line in lines[1:]:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:  # the half line of a killed write
                continue
            cells[key_of(row)] = row
        return cells

    def _write(self, row: dict) -> None:
        self._file.write(json.dumps(json_safe(row)) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        self._write(row)
        self.finished[key_of(row)] = row

    def close(self) -> None:
        self._file.close()


def key_of(row: dict) -> tuple:
    """A cell's grid coordinates: (formulation, direction [deg], phase)."""
    return row["formulation"], float(row["direction_deg"]), float(row["phase"])


def nan_if_none(x):
    return math.nan if x is None else x
