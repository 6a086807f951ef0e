"""Plant configuration validation: every bad value is a ConfigError naming its dotted field."""

import pytest

from cueing.errors import ConfigError
from cueing.plant import N_STATE, PLANT_MODELS, PlantConfig, SensorConfig, build_plant


@pytest.mark.parametrize("field,value", [
    ("model", "beam"),
    ("model", 3),
    ("pitch_wn_rad_s", 0.0),
    ("roll_wn_rad_s", -18.0),
    ("yaw_wn_rad_s", float("nan")),
    ("pitch_zeta", 0.0),
    ("roll_zeta", -0.1),
    ("yaw_zeta", "0.15"),
    ("pitch_v_per_deg", 0.0),
    ("yaw_v_per_deg", True),
    ("pitch_rate_max_dps", 0.0),
    ("roll_rate_max_dps", float("inf")),
    ("pitch_max_deg", -1.0),
    ("pitch_min_deg", 5.0),
    ("yaw_max_deg", 95.0),
    ("arm_ft", 0.0),
    ("pilot_height_ft", float("nan")),
    ("identified_crossover_rad_s", -0.01),
    ("identified_crossover_rad_s", 0.7),  # above the identified band's lower edge 0.628 rad/s
    ("identified_crossover_rad_s", "0.06"),
    ("lti_num", ()),
    ("lti_num", (1.0, 2.0, 3.0)),       # improper against the default 1st-order den below
    ("lti_num", (0.0, 0.0)),
    ("lti_den", (0.0, 1.0, 2.0)),
    ("lti_den", (1.0,)),
    ("lti_den", tuple([1.0] * 10)),     # order 9 > 8
    ("lti_den", "1 2"),
    ("lti_den", (1.0, float("nan"))),
    ("sensor", {"seed": 1}),
])
def test_plant_field_errors_name_the_field(field, value):
    kw = {field: value}
    if field == "lti_num" and value == (1.0, 2.0, 3.0):
        kw["lti_den"] = (1.0, 5.0)
    with pytest.raises(ConfigError) as info:
        PlantConfig(**kw)
    assert info.value.field.split("[")[0] == f"plant.{field}"
    assert str(info.value).startswith(f"plant.{field}")


@pytest.mark.parametrize("field,value", [
    ("sensitivity_v_per_g", 0.0),
    ("sensitivity_v_per_g", -0.5),
    ("noise_v_rms", -1e-3),
    ("drift_v_per_sqrt_s", -1e-4),
    ("offset_v", float("inf")),
    ("bias_v", None),
    ("height_ft", float("nan")),
    ("seed", -1),
    ("seed", 2**53),
    ("seed", 1.5),
    ("seed", True),
])
def test_sensor_field_errors_name_the_field(field, value):
    with pytest.raises(ConfigError) as info:
        SensorConfig(**{field: value})
    assert info.value.field == f"plant.sensor.{field}"


def test_identified_crossover_is_zero_up_to_the_bands_edge():
    assert PlantConfig(identified_crossover_rad_s=0).identified_crossover_rad_s == 0.0
    assert PlantConfig(identified_crossover_rad_s=0.6283).identified_crossover_rad_s == 0.6283


def test_valid_values_are_accepted_and_normalised():
    c = PlantConfig(model="lti", lti_num=[1, 0], lti_den=[1, 5], pitch_zeta=1)
    assert c.lti_num == (1.0, 0.0) and c.lti_den == (1.0, 5.0)
    assert isinstance(c.pitch_zeta, float)
    assert SensorConfig(seed=2**53 - 1).seed == 2**53 - 1


def test_models_listed():
    assert PLANT_MODELS == ("rigid-beam", "identified", "lti")


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan"), "0.01", True])
def test_build_rejects_bad_frame_time(dt):
    with pytest.raises(ConfigError) as info:
        build_plant(PlantConfig(), dt)
    assert info.value.field == "dt_s"


def test_every_model_has_the_same_layout_so_rows_stack():
    plants = [build_plant(PlantConfig(model=m), 1 / 60) for m in PLANT_MODELS]
    assert {p.params.shape for p in plants} == {plants[0].params.shape}
    assert all(p.params.dtype.name == "float64" and p.params.ndim == 1 for p in plants)
    assert all(p.n_state == N_STATE and p.initial_state().shape == (N_STATE,) for p in plants)
    assert [p.model for p in plants] == list(PLANT_MODELS)


def test_config_is_frozen():
    c = PlantConfig()
    with pytest.raises(Exception):
        c.pitch_zeta = 0.7


@pytest.mark.parametrize("field,value", [("adc_bits", -1), ("adc_bits", 33), ("adc_bits", 12.0),
                                         ("adc_bits", True), ("adc_range_v", 0.0)])
def test_converter_field_errors_name_the_field(field, value):
    with pytest.raises(ConfigError) as info:
        SensorConfig(**{field: value})
    assert info.value.field == f"plant.sensor.{field}"


def test_the_default_plant_builds_without_scipy_signal():
    """Importing the plant loads no scipy subpackage (numba itself loads scipy's top level);
    building the default rigid beam loads scipy.linalg only, not scipy.signal."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from cueing.plant import PlantConfig, build_plant\n"
            "assert 'scipy.linalg' not in sys.modules and 'scipy.signal' not in sys.modules, 'import'\n"
            "build_plant(PlantConfig(), 1 / 60)\n"
            "assert 'scipy.signal' not in sys.modules, 'build'\n"
            "build_plant(PlantConfig(model='identified'), 1 / 60)\n"
            "assert 'scipy.signal' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)
