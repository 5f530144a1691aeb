"""Motors as they are sold: datasheet conversions against hand-computed values, the shipped
catalogue, and the ``motors`` keys that name catalogue motors, heating and drive limits."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from voltarm.actuators.datasheet import CATALOGUE, Datasheet, catalogue, load_datasheet
from voltarm.config import load_config
from voltarm.errors import ConfigError, MotorParameterError
from voltarm.experiment import Experiment

ROOT = Path(__file__).resolve().parents[1]
SIM1 = ROOT / "configs" / "scara_sim1.yaml"


def test_the_conversions_of_one_datasheet_match_the_hand_computed_values() -> None:
    # robots/motors/brushed_40mm_48v.yaml, its entries written out: 48 V, 1.16 ohm, 0.33 mH,
    # 60.3 mN m/A, 158 rpm/V, 134 g cm^2, 68 mA at no load
    sheet = load_datasheet("brushed_40mm_48v")
    p = sheet.model()
    kb = 60.0 / (2.0 * math.pi * 158.0)  # V s/rad: 1 / (158 rpm/V in rad/s per V)
    w0 = (48.0 - 1.16 * 0.068) / kb  # rad/s: V = R I0 + Kb w0 at no load
    assert p["R"] == 1.16 and p["v_max"] == 48.0
    assert p["L"] == pytest.approx(0.33e-3, rel=1e-12)
    assert p["Km"] == pytest.approx(0.0603, rel=1e-12)
    assert p["Kb"] == pytest.approx(kb, rel=1e-12) == pytest.approx(0.0604386, rel=1e-6)
    assert p["J"] == pytest.approx(1.34e-5, rel=1e-12)
    assert p["B"] == pytest.approx(0.0603 * 0.068 / w0, rel=1e-12)  # Km I0 = B w0
    # the model's stall torque Km V / R and no-load speed V / (Kb + R B / Km) are the sheet's
    assert p["Km"] * p["v_max"] / p["R"] == pytest.approx(2.500, rel=0.003)  # 2500 mN m
    w_model = p["v_max"] / (p["Kb"] + p["R"] * p["B"] / p["Km"])
    assert w_model == pytest.approx(w0, rel=1e-12)
    assert w_model * 60 / (2 * math.pi) == pytest.approx(7589, rel=0.003)  # rpm
    th = sheet.thermal()
    assert th["resistance"] == pytest.approx(1.7 + 4.6) and th["timeconst"] == 1120.0
    assert th["tempcoef"] == 0.0039 and th["reftemp"] == 25.0


def test_a_sheet_without_resistance_or_constants_takes_them_from_the_nominal_point() -> None:
    # as MuJoCo's nominal: K from the no-load speed, R = K V / stall torque
    sheet = Datasheet(nominal_voltage=24.0, no_load_speed=6000.0, stall_torque=1500.0,
                      rotor_inertia=50.0, electrical_time_constant=0.2)  # fmt: skip
    p = sheet.model()
    k = 24.0 / (6000.0 * 2 * math.pi / 60)
    assert p["Kb"] == pytest.approx(k) and p["Km"] == pytest.approx(k)
    assert p["R"] == pytest.approx(k * 24.0 / 1.5)
    assert p["L"] == pytest.approx(0.2e-3 * p["R"])


def test_every_catalogue_motor_is_a_consistent_datasheet_of_12_to_48_volts() -> None:
    names = catalogue()
    assert len(names) >= 4 and CATALOGUE.name == "motors"
    volts = set()
    for name in names:
        sheet = load_datasheet(name)  # checks the entries agree (Datasheet.check)
        p = sheet.model()
        volts.add(sheet.nominal_voltage)
        assert sheet.stall_torque is not None and sheet.nominal_current is not None
        assert p["Km"] * p["v_max"] / p["R"] == pytest.approx(1e-3 * sheet.stall_torque, rel=0.01)
        # the continuous current heats the winding to its limit at 25 °C ambient (hot R)
        assert sheet.thermal_resistance_winding_housing and sheet.thermal_resistance_housing_ambient
        assert sheet.max_winding_temperature is not None
        rth = sheet.thermal()["resistance"]
        rise = sheet.max_winding_temperature - 25.0
        hot = p["R"] * (1 + 0.0039 * rise)
        assert hot * sheet.nominal_current**2 * rth == pytest.approx(rise, rel=0.02)
    assert min(volts) == 12.0 and max(volts) == 48.0


def test_a_datasheet_that_disagrees_with_itself_is_refused(tmp_path: Path) -> None:
    text = (CATALOGUE / "brushed_40mm_48v.yaml").read_text()
    (tmp_path / "bad.yaml").write_text(text.replace("stall_torque: 2500", "stall_torque: 3500"))
    with pytest.raises(MotorParameterError, match=r"'stall_torque'.*3500 mN m disagrees.*2495"):
        load_datasheet("bad", tmp_path)
    (tmp_path / "worse.yaml").write_text(text.replace("rotor_inertia: 134", "rotor_inertia: x"))
    with pytest.raises(ConfigError, match=r"worse.yaml.*rotor_inertia"):
        load_datasheet("worse", tmp_path)
    with pytest.raises(ConfigError, match=r"no motor 'nope' in the catalogue.*brushed_40mm_48v"):
        load_datasheet("nope")


def _build(*overrides: str) -> Experiment:
    return Experiment.build(load_config(SIM1, ["duration=0.2", *overrides]))


def test_catalogue_motors_by_name_with_the_gear_per_joint() -> None:
    exp = _build("motors={motor: brushed_60mm_48v, r: [0.01, 0.008, 0.004]}")
    m = exp.motors
    np.testing.assert_array_equal(m.r, [0.01, 0.008, 0.004])
    assert m.R.tolist() == [0.37] * 3 and m.v_max.tolist() == [48.0] * 3
    assert m.thermal is None and m.limits is None
    mixed = _build(
        "motors={motor: {joint1: brushed_60mm_48v, joint2: brushed_40mm_48v, "
        "joint3: brushed_32mm_24v}, r: 0.01, v_max: [48, 48, 24]}"
    ).motors
    assert mixed.R.tolist() == [0.37, 1.16, 1.95]
    assert exp.run().completed


def test_catalogue_motor_errors_are_one_line() -> None:
    with pytest.raises(MotorParameterError, match=r"'r'.*needs its gear.*motors.r"):
        _build("motors={motor: brushed_60mm_48v}")
    with pytest.raises(ConfigError, match=r"no motor 'maxon' in the catalogue"):
        _build("motors={motor: maxon, r: 0.01}")
    with pytest.raises(MotorParameterError, match=r"2 names for 3 joints"):
        _build("motors={motor: [brushed_60mm_48v, brushed_60mm_48v], r: 0.01}")
    with pytest.raises(ConfigError, match=r"file.*or motor.*not both"):
        _build("motors={file: ../robots/scara/motors.yaml, motor: brushed_60mm_48v, r: 0.01}")


def test_thermal_comes_from_the_datasheet_or_the_config() -> None:
    th = _build("motors={motor: brushed_40mm_48v, r: 0.01, thermal: {ambient: 40}}").motors.thermal
    assert th is not None
    np.testing.assert_allclose(th.resistance, 6.3)
    np.testing.assert_allclose(th.timeconst, 1120.0)
    np.testing.assert_allclose(th.ambient, 40.0)
    own = _build("motors.thermal={resistance: 2.0, capacitance: 5.0, tempcoef: 0.004}").motors
    assert own.thermal is not None and own.thermal.timeconst.tolist() == [10.0] * 3
    assert own.R.tolist() == [1.6] * 3  # the file's table, the heating on top
    with pytest.raises(MotorParameterError, match=r"only resistance given.*two of"):
        _build("motors.thermal={resistance: 2.0}")
    with pytest.raises(MotorParameterError, match=r"thermal.timeconst.*differs"):
        _build("motors.thermal={resistance: 2.0, capacitance: 5.0, timeconst: 11}")
    with pytest.raises(MotorParameterError, match=r"thermal.resistance.*joint 'joint2'"):
        _build("motors.thermal={resistance: [2.0, -1, 2.0], timeconst: 10}")
    with pytest.raises(ConfigError, match=r"max_winding_temperature.*no thermal model"):
        _build("monitor.max_winding_temperature=120")


def test_saturation_keys() -> None:
    lim = _build("motors.saturation={current: 2.0, current_rate: 500}").motors.limits
    assert lim is not None
    assert lim.current.tolist() == [2.0] * 3 and lim.current_rate.tolist() == [500.0] * 3
    assert np.isinf(lim.torque).all()
    with pytest.raises(MotorParameterError, match=r"saturation.*no limit given"):
        _build("motors.saturation={}")
    with pytest.raises(ConfigError, match=r"motors.saturation.voltage"):
        _build("motors.saturation={voltage: 3}")
    with pytest.raises(MotorParameterError, match=r"saturation.current.*joint 'joint1'.*> 0"):
        _build("motors.saturation={current: 0}")


def test_cogging_keys() -> None:
    cog = _build("motors.cogging={amplitude: 0.02, poles: [6, 6, 12]}").motors.cogging
    assert cog is not None and cog.poles.tolist() == [6.0, 6.0, 12.0]
    assert cog.phase.tolist() == [0.0] * 3
    with pytest.raises(ConfigError, match=r"motors.cogging.poles"):
        _build("motors.cogging={amplitude: 0.02}")
    with pytest.raises(MotorParameterError, match=r"cogging.poles.*joint 'joint1'.*> 0"):
        _build("motors.cogging={amplitude: 0.02, poles: 0}")


def test_a_study_s_identity_hashes_the_catalogue_motors_it_reads() -> None:
    from voltarm.studies.identity import experiment_files

    loaded = load_config(SIM1, ["motors={motor: [brushed_60mm_48v, brushed_40mm_48v, "
                                "brushed_60mm_48v], r: 0.01}"])  # fmt: skip
    files = experiment_files(loaded)
    sheets = sorted(Path(p).name for p in files if Path(p).parent == CATALOGUE)
    assert sheets == ["brushed_40mm_48v.yaml", "brushed_60mm_48v.yaml"]
    assert all(len(files[str(CATALOGUE / s)]) == 64 for s in sheets)  # sha256
