"""[process.spread], [process.operating] and [spec] of a device file (gyrobase.process): parsing, defaults,
round trip, identity, and 30 malformed tables each refused in one line naming the key."""

from __future__ import annotations

import math

import pytest

from gyrobase.device import device_from_dict, load_device
from gyrobase.errors import DeviceError
from gyrobase.process import Distribution, Operating, Spec

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

BASE = load_device("zhang2022")          # [process] theta_deg -2 … 2 deg, temperature_K 240 … 360 K

GOOD = {
    "process": {
        "spread": {"theta_deg": {"distribution": "normal", "mean": 0.0, "sd": 0.4},
                   "theta_mismatch_deg": {"distribution": "normal", "mean": 0.0, "sd": 0.05},
                   "quality_factor": {"distribution": "lognormal", "median": 117.0, "sigma": 0.2}},
        "operating": {"temperature_K": {"low": 240.0, "high": 360.0, "points": 5}},
    },
    "spec": {"allowed_regions": ["A", "B"], "min_sensitivity_m_per_rad_s": 5e-8, "max_nonlinearity": 0.05},
    "gyroscope": {"sense_quality_factor": 150.0, "sense_frequency_split_Hz": -20.0},
}


def test_defaults_when_the_tables_are_absent():
    assert BASE.spread == {}
    assert BASE.operating == Operating() and BASE.operating.temperatures_K == (300.0,)
    assert BASE.spec == Spec() and BASE.spec.allowed_regions == ("A", "B")
    assert "spec" not in BASE.to_dict()


def test_a_full_population_reads_and_round_trips():
    dev = BASE.extend(GOOD, name="wafer")
    assert dev.spread["theta_deg"] == Distribution("normal", 0.0, 0.4)
    assert dev.spread["quality_factor"].kind == "lognormal"
    assert dev.operating.temperatures_K == (240.0, 270.0, 300.0, 330.0, 360.0)
    assert dev.spec.min_sensitivity_m_per_rad_s == 5e-8 and dev.spec.max_output_change is None
    assert dev.gyroscope["sense_frequency_split_Hz"] == -20.0
    again = device_from_dict(dev.to_dict())
    assert (again.spread, again.operating, again.spec, again.sha256) == (dev.spread, dev.operating, dev.spec, dev.sha256)
    # not part of the stiffness identity: a surrogate of the base device stays valid
    assert dev.stiffness_sha256 == BASE.stiffness_sha256 and dev.sha256 != BASE.sha256


def test_fixed_temperature_and_truncated_theta():
    dev = BASE.extend({"process": {"operating": {"temperature_K": {"low": 300.0, "high": 300.0, "points": 1}},
                                   "spread": {"theta_deg": {"distribution": "normal", "mean": 0.0, "sd": 1.0,
                                                            "low": -2.0, "high": 2.0}}}})
    assert dev.operating.temperatures_K == (300.0,)
    assert dev.spread["theta_deg"].support() == (-2.0, 2.0)


def spread(key, table):
    return {"process": {"spread": {key: table}}}


def operating(table):
    return {"process": {"operating": table}}


T = lambda low, high, points: {"temperature_K": {"low": low, "high": high, "points": points}}  # noqa: E731

BAD = [
    (spread("theta_deg", {"distribution": "gaussian", "mean": 0.0, "sd": 0.4}), "[process.spread] theta_deg.distribution"),
    (spread("theta_deg", {"mean": 0.0, "sd": 0.4}), "[process.spread] theta_deg.distribution"),
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0}), "[process.spread] theta_deg lacks"),
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0, "sd": 0.0}), "[process.spread] theta_deg.sd"),
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0, "sd": -0.1}), "[process.spread] theta_deg.sd"),
    (spread("theta_deg", {"distribution": "normal", "mean": "0", "sd": 0.4}), "[process.spread] theta_deg.mean"),
    (spread("theta_deg", {"distribution": "normal", "mean": math.nan, "sd": 0.4}), "[process.spread] theta_deg.mean"),
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0, "sd": 0.6}), "[process.spread] theta_deg"),   # 4 sd > 2°
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0, "sd": 0.4, "low": 1.0, "high": -1.0}),
     "[process.spread] theta_deg.high"),
    (spread("theta_deg", {"distribution": "normal", "mean": 0.0, "sd": 0.01, "low": 1.5, "high": 1.9}),
     "[process.spread] theta_deg: the truncation"),
    (spread("theta_deg", {"distribution": "uniform", "low": -3.0, "high": 1.0}), "[process.spread] theta_deg"),
    (spread("theta_deg", {"distribution": "uniform", "low": 1.0, "high": 1.0}), "[process.spread] theta_deg.high"),
    (spread("theta_deg", {"distribution": "uniform", "low": -1.0, "high": 1.0, "sd": 2}), "[process.spread] theta_deg"),
    (spread("theta_deg", {"distribution": "fixed"}), "[process.spread] theta_deg lacks"),
    (spread("theta_deg", 0.5), "[process.spread] theta_deg must be a table"),
    (spread("quality_factor", {"distribution": "lognormal", "median": -117.0, "sigma": 0.2}),
     "[process.spread] quality_factor.median"),
    (spread("quality_factor", {"distribution": "lognormal", "median": 117.0, "sigma": 5.0}),
     "[process.spread] quality_factor.sigma"),
    (spread("quality_factor", {"distribution": "normal", "mean": 117.0, "sd": 40.0}), "[process.spread] quality_factor"),
    (spread("fingers_per_side", {"distribution": "fixed", "value": 100}), "[process.spread] fingers_per_side"),
    (spread("comb_gap_x0_m", {"distribution": "fixed", "value": 3e-5}), "[process.spread] comb_gap_x0_m"),
    (spread("colour", {"distribution": "fixed", "value": 1.0}), "'colour'"),
    (spread("edge_shift_m", {"distribution": "normal", "mean": 0.0, "sd": 1e-7}), "[process.spread] edge_shift_m"),
    (spread("theta_mismatch_deg", {"distribution": "uniform", "low": -6.0, "high": 0.0}),
     "[process.spread] theta_mismatch_deg"),
    (operating(T(240.0, 360.0, 1)), "[process.operating] temperature_K"),
    (operating(T(300.0, 300.0, 3)), "[process.operating] temperature_K"),
    (operating(T(360.0, 240.0, 5)), "[process.operating] temperature_K.high"),
    (operating(T(240.0, 360.0, 500)), "[process.operating] temperature_K.points"),
    (operating(T(200.0, 360.0, 5)), "[process.operating] temperature_K.low"),
    (operating(T(240.0, 360.0, 2.5)), "[process.operating] temperature_K.points"),
    (operating({"temperature_K": {"low": 240.0, "high": 360.0}}), "[process.operating] temperature_K lacks"),
    (operating({"temperatures": T(240.0, 360.0, 5)["temperature_K"]}), "[process.operating]"),
    (operating({"reference_K": 100.0}), "[process.operating] reference_K"),
    ({"spec": {"allowed_regions": ["A", "E"]}}, "[spec] allowed_regions"),
    ({"spec": {"allowed_regions": []}}, "[spec] allowed_regions"),
    ({"spec": {"allowed_regions": "AB"}}, "[spec] allowed_regions"),
    ({"spec": {"min_sensitivity_m_per_rad_s": -1e-8}}, "[spec] min_sensitivity_m_per_rad_s"),
    ({"spec": {"max_nonlinearity": 0.0}}, "[spec] max_nonlinearity"),
    ({"spec": {"max_output_change": "5 %"}}, "[spec] max_output_change"),
    ({"spec": {"max_frequency_split_Hz": -3.0}}, "[spec] max_frequency_split_Hz"),
    ({"spec": {"min_voltage_margin_V": math.inf}}, "[spec] min_voltage_margin_V"),
    ({"spec": {"max_drift": 0.1}}, "[spec]"),
    ({"gyroscope": {"sense_quality_factor": 0.0}}, "[gyroscope] sense_quality_factor"),
    ({"gyroscope": {"sense_frequency_split_Hz": "10 Hz"}}, "[gyroscope] sense_frequency_split_Hz"),
]


@pytest.mark.parametrize(("overrides", "key"), BAD, ids=[f"{i}" for i in range(len(BAD))])
def test_malformed_tables_are_refused_in_one_line_naming_the_key(overrides, key):
    with pytest.raises(DeviceError) as info:
        BASE.extend(overrides)
    message = str(info.value)
    assert "\n" not in message and key in message, message
