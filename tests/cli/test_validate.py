"""``master validate``: every bundled scenario is clean, warnings included (``--strict``),
so the README's first command and each documented scenario print no warning."""
from __future__ import annotations

from pathlib import Path

from master.cli.main import main

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.yaml"))


def test_every_bundled_scenario_validates_clean_under_strict(fmu_dir, capsys):
    assert len(SCENARIOS) >= 13
    code = main(["validate", "--strict", "--fmu-dir", str(fmu_dir), *map(str, SCENARIOS)])
    out = capsys.readouterr()
    assert code == 0, out.out + out.err
    assert "warning" not in (out.out + out.err).lower()
