"""One parameter model: each parameter declared once (protodisk.config and
protodisk.ic.models); the engine's structs, the default run file and the
reference page follow it, and a field on one side only is refused at the
Python → Rust boundary."""

import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import create_model

from protodisk import _engine, ic
from protodisk.config import Numerics, Physics, RunFile, SimulationConfig
from protodisk.parameter_reference import default_run_file, reference_page
from protodisk.parameters import engine_fields, engine_section, parameter
from protodisk.simulation import _engine_particles, engine_context

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DOCS = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def test_the_engine_structs_have_the_declared_fields():
    fields = _engine.parameter_fields()
    assert fields["physics"] == engine_fields(Physics)
    assert fields["numerics"] == engine_fields(Numerics)
    assert fields["context"] == list(engine_context(1.0, 1.0, None, None))
    # What Python resolves first is marked in the declaration, not dropped silently.
    assert set(Physics.model_fields) - set(fields["physics"]) == {"temperature_table", "mu"}


def test_the_default_run_file_is_the_declaration():
    text = default_run_file()
    assert RunFile.model_validate(tomllib.loads(text)) == RunFile()
    # Each field with its doc, unit and bounds, e.g.:
    assert (
        "# snapshot interval, at least numerics.base_step_years (in yr; > 0)\n"
        "snapshot_every_years = 2.55"
    ) in text
    assert "# cooling_time_years =" in text  # no default: left as a comment


def test_the_reference_page_is_generated_from_the_declaration():
    assert DOCS.read_text() == reference_page(), (
        "docs/parameters.md differs from the declarations: regenerate it with "
        "python -c 'import protodisk.parameter_reference as p; p.write_reference()'"
    )


def test_a_parameter_added_to_the_declaration_reaches_every_artefact(monkeypatch):
    """A new physics field appears in the run file, the defaults file and the
    docs — and the engine, whose struct lacks it, refuses it by name."""
    import protodisk.config as config_module
    import protodisk.parameter_reference as reference

    Wider = create_model(
        "Physics",
        __base__=Physics,
        drag_coefficient=(float, parameter(0.5, "gas drag on the planet", "yr^-1", ge=0)),
    )
    WiderRun = create_model("RunFile", __base__=RunFile, physics=(Wider, Wider()))
    monkeypatch.setattr(config_module, "RunFile", WiderRun)
    monkeypatch.setattr(reference, "RunFile", WiderRun)

    run = WiderRun.model_validate({"physics": {"drag_coefficient": 0.25}})
    assert run.physics.drag_coefficient == 0.25
    assert "# gas drag on the planet (in yr^-1; ≥ 0)\ndrag_coefficient = 0.5" in (
        reference.default_run_file()
    )
    assert "| `drag_coefficient` | `0.5` | yr^-1 | ≥ 0 | gas drag on the planet |" in (
        reference.reference_page()
    )
    with pytest.raises(_engine.InvalidArgumentError, match="physics.drag_coefficient: unknown"):
        create_engine(physics=engine_section(run.physics))


def create_engine(physics=None, numerics=None, context=None):
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=300, seed=4)
    config = SimulationConfig(physics={"eos": "isothermal-fixed"})
    gas, bodies = _engine_particles(snap, config.physics, 1.0, np.array([False]))
    return _engine.Engine.create(
        gas,
        bodies,
        True,
        engine_section(config.physics) if physics is None else physics,
        engine_section(config.numerics) if numerics is None else numerics,
        engine_context(1.0, 1.0, None, None) if context is None else context,
        0.0,
    )


def test_the_boundary_takes_the_declared_sections():
    assert create_engine().base_steps == 0


@pytest.mark.parametrize("section", ["physics", "numerics", "context"])
def test_an_unknown_or_missing_parameter_is_refused_at_the_boundary(section):
    config = SimulationConfig(physics={"eos": "isothermal-fixed"})
    sections = {
        "physics": engine_section(config.physics),
        "numerics": engine_section(config.numerics),
        "context": engine_context(1.0, 1.0, None, None),
    }
    first = next(iter(sections[section]))
    unknown = {**sections[section], "misspelt_name": 1.0}
    with pytest.raises(_engine.InvalidArgumentError, match=rf"{section}.misspelt_name: unknown"):
        create_engine(**{section: unknown})
    missing = {k: v for k, v in sections[section].items() if k != first}
    with pytest.raises(_engine.InvalidArgumentError, match=rf"{section}.{first}: missing"):
        create_engine(**{section: missing})


def test_a_wrong_type_is_refused_at_the_boundary_naming_the_field():
    config = SimulationConfig(physics={"eos": "isothermal-fixed"})
    numerics = engine_section(config.numerics) | {"max_rung": "deep"}
    with pytest.raises(_engine.InvalidArgumentError, match="numerics.max_rung"):
        create_engine(numerics=numerics)


def test_the_former_name_of_eta_accel_is_accepted_once():
    assert Numerics.model_validate({"eta": 0.2}).eta_accel == 0.2
    with pytest.raises(ValueError, match="eta"):
        Numerics.model_validate({"eta": 0.2, "eta_accel": 0.3})
