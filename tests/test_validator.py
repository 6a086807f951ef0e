"""The one validator of core and plant settings (``cueing.typedconfig.validate``): the same
check and the same one-line error naming the setting, whether the value comes from ``--set``,
a TOML file, a preset or Python."""

import dataclasses
import math
import tomllib
import typing

import numpy as np
import pytest

import cueing.presets
from cueing.batch import run_open_loop
from cueing.config import CueingConfig, HeaveConfig
from cueing.core import compile_params
from cueing.errors import ConfigError
from cueing.layout import N_INPUTS, N_OUTPUTS, O_THETA_CMD_DEG, U_ACCEL_MEAS_V, U_AZ_FPS2, U_QBAR_PSF
from cueing.plant import PlantConfig, SensorConfig
from cueing.presets import load_config
from cueing.typedconfig import from_mapping

# (--set item, setting named, what the message must say: the requirement with its unit)
BAD = [
    ("heave.tau_il_s=-0.3", "heave.tau_il_s", "must be positive, got -0.3 s"),
    ("heave.kp=fast", "heave.kp", "expected a number, got 'fast'"),
    ("heave.washout_order=2.0", "heave.washout_order", "expected an integer"),
    ("heave.washout_order=0", "heave.washout_order", "must lie in [1, 3]"),
    ("tilt.enabled=1", "tilt.enabled", "expected true or false"),
    ("accel.bias_samples=9", "accel.bias_samples", "must lie in [1, 8]"),
    ("limits.pitch_max_deg=-2", "limits.pitch_max_deg", "must be positive (the clamps bracket neutral), got -2.0 deg"),
    ("limits.roll_v_per_deg=0", "limits.roll_v_per_deg", "must not be 0"),
    ("safety.qbar_jump_psf=inf", "safety.qbar_jump_psf", "must be finite"),
    ("plant.pitch_zeta=-0.5", "plant.pitch_zeta", "must be positive, got -0.5"),
    ("plant.arm_ft=0", "plant.arm_ft", "must be positive, got 0.0 ft"),
    ("plant.yaw_max_deg=90", "plant.yaw_max_deg", "must lie in (0, 90) deg"),
    ("plant.roll_min_deg=0", "plant.roll_min_deg", "must lie in (-90, 0) deg"),
    ("plant.model=beam", "plant.model", "must be one of 'rigid-beam', 'identified', 'lti', got 'beam'"),
    ("plant.lti_den=[1, nan]", "plant.lti_den[1]", "must be finite"),
    ("plant.sensor.adc_bits=33", "plant.sensor.adc_bits", "must lie in [0, 32] (0: no converter)"),
    ("plant.sensor.noise_v_rms=-1e-6", "plant.sensor.noise_v_rms", "must be zero or positive, got -1e-06 V rms"),
    ("plant.sensor.seed=0.5", "plant.sensor.seed", "expected an integer"),
]


@pytest.mark.parametrize("item, name, need", BAD)
def test_a_bad_override_is_one_line_naming_the_setting_and_its_source(item, name, need):
    with pytest.raises(ConfigError) as exc:
        load_config("final", [item])
    assert exc.value.field == name
    assert str(exc.value).startswith(f"final with overrides: {name}: ")
    assert need in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("item, name, need", BAD)
def test_a_toml_file_and_an_override_get_the_same_message(item, name, need, tmp_path):
    """The same value in a file is the same error, named by the file instead of the override."""
    with pytest.raises(ConfigError) as by_set:
        load_config("final", [item])
    path, value = item.split("=", 1)
    *tables, key = path.split(".")
    f = tmp_path / "mine.toml"
    f.write_text((f"[{'.'.join(tables)}]\n" if tables else "") + f"{key} = {_toml(value)}\n")
    with pytest.raises(ConfigError) as by_file:
        load_config(str(f))
    assert (by_file.value.field, by_file.value.message) == (by_set.value.field, by_set.value.message)
    assert str(by_file.value).startswith(f"{f}: {name}: ")


def _toml(value: str) -> str:
    """The --set value as TOML text (a bare word, which --set reads as a string, quoted)."""
    try:
        tomllib.loads(f"v = {value}")
        return value
    except tomllib.TOMLDecodeError:
        return f'"{value}"'


@pytest.mark.parametrize("build, name, message", [
    (lambda: HeaveConfig(tau_il_s=-0.3), "heave.tau_il_s", "must be positive, got -0.3 s"),
    (lambda: HeaveConfig(kp="1.5"), "heave.kp", "expected a number, got '1.5'"),
    (lambda: PlantConfig(pitch_zeta=-0.5), "plant.pitch_zeta", "must be positive, got -0.5"),
    (lambda: PlantConfig(pitch_zeta="0.5"), "plant.pitch_zeta", "expected a number, got '0.5'"),
    (lambda: SensorConfig(adc_bits=True), "plant.sensor.adc_bits", "expected an integer, got True"),
    (lambda: CueingConfig(plant={"arm_ft": 12.0}), "plant", "expected a PlantConfig"),
])
def test_python_construction_goes_through_the_same_validator(build, name, message):
    with pytest.raises(ConfigError) as exc:
        build()
    assert exc.value.field == name and exc.value.message.startswith(message)


def test_a_bad_preset_names_the_preset_and_the_setting(monkeypatch):
    presets = {"mine": {"heave": {"tau_il_s": 0.0}}, "theirs": {"plant": {"sensor": {"adc_bits": -1}}}}
    monkeypatch.setattr(cueing.presets, "_presets", lambda: presets)
    with pytest.raises(ConfigError, match=r"^mine: heave\.tau_il_s: must be positive, got 0\.0 s$"):
        load_config("mine")
    with pytest.raises(ConfigError, match=r"^theirs: plant\.sensor\.adc_bits: must lie in \[0, 32\]"):
        load_config("theirs")


@pytest.mark.parametrize("item, name, suggested", [
    ("heave.kpp=1", "heave.kpp", "heave.kp"),
    ("heave.tau_il=0.3", "heave.tau_il", "heave.tau_il_s"),
    ("plant.pich_zeta=0.5", "plant.pich_zeta", "plant.pitch_zeta"),
    ("plant.sensor.noise_rms=0", "plant.sensor.noise_rms", "plant.sensor.noise_v_rms"),
    ("plant.sensr.seed=1", "plant.sensr", "plant.sensor"),  # the first unknown part is named
])
def test_an_unknown_name_suggests_the_nearest_known_one(item, name, suggested):
    with pytest.raises(ConfigError) as exc:
        load_config("final", [item])
    assert exc.value.field == name
    assert exc.value.message.startswith(f"unknown setting (did you mean {suggested!r}? known here: ")


def test_an_unknown_name_far_from_any_lists_the_known_ones_without_a_guess():
    with pytest.raises(ConfigError) as exc:
        load_config("final", ["plant.sensor.xyzzy=1"])
    assert exc.value.field == "plant.sensor.xyzzy"
    assert "did you mean" not in exc.value.message and "noise_v_rms" in exc.value.message


@pytest.mark.parametrize("item, ok", [
    ("plant.sensor.adc_bits=0", True), ("plant.sensor.adc_bits=32", True), ("plant.sensor.adc_bits=-1", False),
    ("plant.pitch_max_deg=89.999", True), ("plant.pitch_max_deg=90", False),
    ("plant.identified_crossover_rad_s=0", True), ("plant.identified_crossover_rad_s=0.63", False),
    ("heave.kp=0", True), ("heave.tau_il_s=0", False),
    ("accel.bias_stride_frames=1", True), ("accel.bias_stride_frames=0", False),
])
def test_closed_bounds_admit_their_end_and_open_bounds_do_not(item, ok):
    if ok:
        load_config("final", [item])
    else:
        with pytest.raises(ConfigError):
            load_config("final", [item])


def _float_settings(cls, prefix):
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _float_settings(hints[f.name], f"{prefix}{f.name}.")
        elif hints[f.name] is float:
            yield f"{prefix}{f.name}"


@pytest.mark.parametrize("name", list(_float_settings(CueingConfig, "")))
def test_every_number_of_core_and_plant_refuses_nan_by_name(name):
    *tables, key = name.split(".")
    data = {key: math.nan}
    for t in reversed(tables):
        data = {t: data}
    with pytest.raises(ConfigError) as exc:
        from_mapping(CueingConfig, data, source="t.toml")
    assert exc.value.field == name and str(exc.value).startswith(f"t.toml: {name}: must ")


def test_values_are_normalised_alike_in_core_and_plant():
    heave, plant = HeaveConfig(kp=3, sc2=0), PlantConfig(pitch_zeta=1, lti_num=[1, 0])
    assert type(heave.kp) is float and type(heave.sc2) is float and type(plant.pitch_zeta) is float
    assert plant.lti_num == (1.0, 0.0)
    assert CueingConfig(heave=heave, plant=plant) == from_mapping(
        CueingConfig, {"heave": {"kp": 3.0, "sc2": 0.0}, "plant": {"pitch_zeta": 1.0, "lti_num": [1.0, 0.0]}})


def test_an_infinite_reference_time_constant_holds_the_engage_value():
    """``options.reference_tau_s = inf`` (its rule admits inf, as the table documents): the same
    command, bit for bit, as a time constant so long that the re-centring rounds away."""
    n = 600
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2] = -31.832
    u[60:, U_AZ_FPS2] += 2.0
    u[:, U_QBAR_PSF] = 134.0
    u[:, U_ACCEL_MEAS_V] = 0.5
    theta = []
    for tau in ("inf", "1e300"):
        out = np.zeros((1, n, N_OUTPUTS))
        run_open_loop(compile_params(load_config("fc1/cw-3", [f"options.reference_tau_s={tau}"]), 1 / 60)[None, :],
                      u, out)
        theta.append(out[0, :, O_THETA_CMD_DEG])
    assert np.abs(theta[0]).max() > 0.1
    assert theta[0].tobytes() == theta[1].tobytes()
