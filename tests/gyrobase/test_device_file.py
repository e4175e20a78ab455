"""The device file format's refusals: every number within its quantity's physical range (one line naming
the table and key, with the likely unit slip), numbers a double cannot hold, user-file ``extends`` with
its cycle check, inherited descriptions, and the optional process axes edge_shift_m and height_m."""

from __future__ import annotations

import shutil

import pytest

import gyrobase.device as gd
from gyrobase.device import RULES, DeviceError, load_device

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

SOI50 = (gd.shipped_devices_dir() / "soi50.toml").read_text()
HEAD = 'schema = "gyrobeam/device"\nschema_version = 1\n'
SPRINGS = {"flexure": {"supports": "springs", "series_spring_N_per_m": 400.0, "axial_support_N_per_m": 3e5,
                       "series_spring_theta_scaling": "bending"}}


def _base_for(dotted: str) -> gd.Device:
    """A device that has the key `dotted` (cubic constants need a cubic material, springs a springs device)."""
    table, key = dotted.split(".", 1)
    if table == "material" and key.startswith(("c11", "c12", "c44")):
        return load_device("zhang2022-si110")
    if dotted in ("flexure.series_spring_N_per_m", "flexure.axial_support_N_per_m"):
        return load_device("soi50").extend(SPRINGS, name="springs")
    return load_device("zhang2022")


def _override(dotted: str, value: float) -> dict:
    """The extend() overrides that put `value` at `dotted` (a process range gets it as its start)."""
    table, _, key = dotted.rpartition(".")
    if table == "process":
        step = 80e-6 - value if key == "height_m" else 1.0
        return {"process": {key: {"start": value, "stop": value + step, "step": step}}}
    out: dict = {}
    node = out
    for part in table.split("."):
        node = node.setdefault(part, {})
    node[key] = value
    return out


def _where(dotted: str) -> str:
    """How a refusal names the dotted key: '[table] key' ('[process] key.start' for a range)."""
    table, _, key = dotted.rpartition(".")
    return f"[{table}] {key}.start" if table == "process" else f"[{table}] {key}"


POSITIVE = sorted(k for k, rule in RULES.items() if rule.low > 0)


def test_no_numeric_key_has_an_open_zero_lower_bound():
    """Every key either admits zero as a physical value (ν, coefficients, θ, stroke start, edge shift) or
    has a positive physical lower bound; none is 'anything above 0'."""
    zero_ok = {k for k, rule in RULES.items() if rule.accepts(0.0)}
    assert all(RULES[k].low > 0 for k in set(RULES) - zero_ok)
    assert zero_ok == {"material.poisson_ratio", "material.temperature_coefficient_per_K",
                       "material.thermal_expansion_per_K", "material.c11_temperature_coefficient_per_K",
                       "material.c12_temperature_coefficient_per_K", "material.c44_temperature_coefficient_per_K",
                       "flexure.external_beams", "flexure.internal_segments", "flexure.calibration.theta_deg",
                       "process.theta_deg", "process.displacement_m", "process.edge_shift_m",
                       "gyroscope.sense_frequency_split_Hz"}                  # 0 Hz: matched modes


@pytest.mark.parametrize("dotted", POSITIVE)
def test_1e_300_is_refused_in_one_line_naming_the_key(dotted):
    """The probe's finding: 10 of 74 device files with a 1e-300 value passed validation."""
    with pytest.raises(DeviceError) as err:
        _base_for(dotted).extend(_override(dotted, 1e-300))
    message = str(err.value)
    assert _where(dotted) in message and "1e-300" in message and "\n" not in message


# (dotted key, value, what the one line must say): unit slips a designer makes
SLIPS = [
    ("material.youngs_modulus_Pa", 160, "youngs_modulus_Pa = 160 is not allowed: it must be a finite number in "
                                        "[1e9, 1e12] Pa; did you mean 160e9 (160 GPa)?"),
    ("material.c44_Pa", 79.6, "did you mean 79.6e9 (79.6 GPa)?"),
    ("section.width_top_m", 15, "did you mean 15e-6 (15 µm)?"),
    ("section.width_top_m", 8e-3, "[section] width_top_m = 0.008 is not allowed: it must be a finite number in "
                                  "[1e-7, 0.001] m; did you mean 8e-6 (8 µm)?"),
    ("section.height_m", 80, "did you mean 80e-6 (80 µm)?"),
    ("flexure.external_length_m", 800, "did you mean 800e-6 (800 µm)?"),
    ("gyroscope.proof_mass_kg", 0.697, "did you mean 6.97e-7 (697 µg)?"),
    ("gyroscope.permittivity_F_per_m", 8.85, "did you mean 8.85e-12 (8.85 pF/m)?"),
    ("gyroscope.finger_gap_m", 4, "did you mean 4e-6 (4 µm)?"),
    ("material.reference_temperature_K", -40.0, "did you mean 233.15 K (-40 °C)?"),
    ("material.reference_temperature_K", 19000.0, "reference_temperature_K = 19000.0 is not allowed: it must be a "
                                                  "finite number in [100, 1000] K."),
    ("process.temperature_K", 2000.0, "[process] temperature_K.start = 2000.0 is not allowed"),
    ("gyroscope.quality_factor", 0.5, "[gyroscope] quality_factor = 0.5 is not allowed: it must be a finite number "
                                      "in [1, 1e7]."),
]


@pytest.mark.parametrize("dotted, value, expected", SLIPS, ids=[f"{s[0]}={s[1]}" for s in SLIPS])
def test_unit_slips_name_what_was_probably_meant(dotted, value, expected):
    with pytest.raises(DeviceError) as err:
        _base_for(dotted).extend(_override(dotted, value))
    assert expected in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("section, expected", [
    ({"width_top_m": 400e-6}, "[section] width_top_m = 0.0004 is not small against the beams' length: the "
                              "shortest beam, [flexure] external_length_m = 0.0007, must be at least 5 times"),
    ({"width_top_m": 60e-6, "height_m": 150e-6}, "[section] height_m = 0.00015 is not small against the beams' "
                                                  "length"),
])
def test_a_section_must_be_small_against_the_beams_length(section, expected):
    """A beam of soi50's 700 µm whose width or height is over a fifth of its length is no beam."""
    with pytest.raises(DeviceError) as err:
        load_device("soi50").extend({"section": section})
    assert expected in str(err.value)
    deep = {"section": {"width_top_m": 60e-6, "height_m": 130e-6}, "gyroscope": {"finger_gap_m": 6e-6}}
    assert load_device("soi50").extend(deep).section["height_m"] == 130e-6  # 700 µm > 5 x 130 µm


@pytest.mark.parametrize("old, new, expected", [
    ("youngs_modulus_Pa = 169e9", "youngs_modulus_Pa = 1" + "0" * 400, "[material] youngs_modulus_Pa = 1000"),
    ("stop = 1.5, step = 0.5 }", "stop = 1" + "0" * 400 + ", step = 0.5 }", "[process] theta_deg.stop = 1000"),
    ("start = -1.5, stop", "start = -1e-400, stop", "[process] theta_deg.start = -1e-400 underflows a double (it "
                                                    "would be read as -0.0)"),
    ("youngs_modulus_Pa = 169e9", "youngs_modulus_Pa = 1e400", "[material] youngs_modulus_Pa = '1e400' overflows"),
    ("quality_factor = 500.0", "quality_factor = 5e-400", "[gyroscope] quality_factor = '5e-400' underflows"),
])
def test_numbers_a_double_cannot_hold_are_refused_in_one_line(tmp_path, old, new, expected):
    """A 401-digit number ended in OverflowError, and 1e-400 was read as 0 without a word."""
    assert old in SOI50
    path = tmp_path / "dev.toml"
    path.write_text(SOI50.replace(old, new, 1))
    with pytest.raises(DeviceError) as err:
        load_device(path)
    assert expected.replace("'", "") in str(err.value).replace("'", "") and "\n" not in str(err.value)


# ----- extends a file of the user's ---------------------------------------------------------------------
def test_extends_names_a_device_file_relative_to_the_extending_file(tmp_path):
    (tmp_path / "lab").mkdir()
    (tmp_path / "lab" / "base.toml").write_text(HEAD + 'name = "lab-base"\nextends = "soi50"\n'
                                                'description = "our base"\n[gyroscope]\nquality_factor = 300.0\n')
    child = tmp_path / "mine.toml"
    child.write_text(HEAD + 'name = "mine"\nextends = "lab/base.toml"\n[section]\nwidth_top_m = 12e-6\n')
    d = load_device(child)
    assert (d.name, d.gyroscope["quality_factor"], d.section["width_top_m"]) == ("mine", 300.0, 12e-6)
    assert d.flexure == load_device("soi50").flexure
    assert d.description == "our base" and d.description_inherited_from == "lab-base"
    assert d.to_dict()["description_inherited_from"] == "lab-base"
    assert gd.device_from_dict(d.to_dict()).description_inherited_from == "lab-base"  # round trip
    # where a description came from is no part of the identity
    assert d.sha256 == d.extend({"description": "our base"}).sha256


def test_an_inherited_description_names_the_first_device_that_wrote_it(tmp_path):
    (tmp_path / "a.toml").write_text(HEAD + 'name = "a"\nextends = "soi50"\n')
    (tmp_path / "b.toml").write_text(HEAD + 'name = "b"\nextends = "a.toml"\n')
    assert load_device(tmp_path / "b.toml").description_inherited_from == "soi50"
    (tmp_path / "c.toml").write_text(HEAD + 'name = "c"\nextends = "a.toml"\ndescription = "own"\n')
    c = load_device(tmp_path / "c.toml")
    assert c.description == "own" and c.description_inherited_from == "" and "description_inherited_from" \
        not in c.to_dict()
    assert load_device("zhang2022-si110").description_inherited_from == ""  # it writes its own


def test_the_inherited_marker_is_not_written_in_a_file(tmp_path):
    (tmp_path / "a.toml").write_text(HEAD + 'name = "a"\nextends = "soi50"\ndescription_inherited_from = "x"\n')
    with pytest.raises(DeviceError, match="description_inherited_from is not written in a device file"):
        load_device(tmp_path / "a.toml")


def test_an_extends_cycle_is_refused_in_one_line_naming_it(tmp_path):
    (tmp_path / "a.toml").write_text(HEAD + 'name = "a"\nextends = "b.toml"\n')
    (tmp_path / "b.toml").write_text(HEAD + 'name = "b"\nextends = "./a.toml"\n')
    with pytest.raises(DeviceError) as err:
        load_device(tmp_path / "a.toml")
    message = str(err.value)
    assert "makes a cycle:" in message and "\n" not in message
    assert message.count("a.toml") == 3 and message.count("b.toml") == 2  # a -> b -> a, as the files say
    (tmp_path / "self.toml").write_text(HEAD + 'name = "self"\nextends = "self.toml"\n')
    with pytest.raises(DeviceError, match="makes a cycle"):
        load_device(tmp_path / "self.toml")


def test_a_missing_or_misnamed_base_is_one_line(tmp_path):
    (tmp_path / "a.toml").write_text(HEAD + 'name = "a"\nextends = "nosuch.toml"\n')
    with pytest.raises(DeviceError, match="nosuch.toml: the device file does not exist"):
        load_device(tmp_path / "a.toml")
    (tmp_path / "b.toml").write_text(HEAD + 'name = "b"\nextends = "nosuch"\n')
    with pytest.raises(DeviceError, match="it must name a shipped device, one of .* or a device file"):
        load_device(tmp_path / "b.toml")


def test_a_changed_base_file_is_read_again(tmp_path):
    """The cache checks every file of the chain: editing the base changes the loaded child."""
    import os

    base, child = tmp_path / "base.toml", tmp_path / "child.toml"
    base.write_text(HEAD + 'name = "base"\nextends = "soi50"\n[gyroscope]\nquality_factor = 300.0\n')
    child.write_text(HEAD + 'name = "child"\nextends = "base.toml"\n')
    assert load_device(child).gyroscope["quality_factor"] == 300.0
    base.write_text(base.read_text().replace("300.0", "310.0"))
    os.utime(base, ns=(base.stat().st_atime_ns, base.stat().st_mtime_ns + 10**9))
    assert load_device(child).gyroscope["quality_factor"] == 310.0


# ----- edge shift and height axes ------------------------------------------------------------------------
def test_without_the_new_axes_a_device_behaves_as_before():
    d = load_device("zhang2022")
    assert d.grid("edge_shift_m") == (0.0,) and d.grid("height_m") == (80e-6,)
    assert list(d.axes()) == ["theta_deg", "temperature_K"]
    assert "edge_shift_m" not in d.to_dict()["process"]


def test_edge_shift_and_height_ranges_expand_like_the_others():
    d = load_device("zhang2022").extend({"process": {
        "edge_shift_m": {"start": -0.2e-6, "stop": 0.2e-6, "step": 0.1e-6},
        "height_m": {"start": 76e-6, "stop": 84e-6, "step": 2e-6}}}, name="axes")
    assert d.grid("edge_shift_m") == (-2e-07, -1e-07, 0.0, 1e-07, 2e-07)
    assert d.grid("height_m") == (7.6e-05, 7.8e-05, 8e-05, 8.2e-05, 8.4e-05)
    assert list(d.axes()) == ["theta_deg", "temperature_K", "edge_shift_m", "height_m"]
    assert d.stiffness_sha256 == load_device("zhang2022").stiffness_sha256  # ranges are not the stiffness
    with pytest.raises(DeviceError, match=r"\[process\] has no range 'width_m'"):
        d.grid("width_m")


def test_the_bottom_width_is_checked_at_every_corner_of_the_ranges():
    """15 µm beams at θ = ±2° lose 2·80 µm·tan 2° = 5.6 µm; an over-etch of -3 µm per sidewall and a 100 µm
    layer leave 9 - 6.98 = 2.0 µm, -4.5 µm per sidewall leaves a negative bottom width: refused at that corner."""
    ok = load_device("zhang2022").extend({"process": {
        "edge_shift_m": {"start": -3e-6, "stop": 0.0, "step": 1e-6},
        "height_m": {"start": 80e-6, "stop": 100e-6, "step": 10e-6}}})
    assert min(ok.grid("edge_shift_m")) == -3e-6
    with pytest.raises(DeviceError) as err:
        load_device("zhang2022").extend({"process": {
            "edge_shift_m": {"start": -4.5e-6, "stop": 0.0, "step": 0.5e-6},
            "height_m": {"start": 80e-6, "stop": 100e-6, "step": 10e-6}}})
    message = str(err.value)
    assert "[section] width_top_m = 1.5e-05 is too narrow for the device's process ranges" in message
    assert "at the corner theta = " in message and "edge_shift_m = -4.5e-06, height_m = 0.0001" in message


def test_a_device_file_with_the_new_axes(tmp_path):
    path = tmp_path / "axes.toml"
    path.write_text(SOI50.replace("[process]\n", "[process]\nedge_shift_m = { start = -0.2e-6, stop = 0.2e-6, "
                                                 "step = 0.1e-6 }\nheight_m = { start = 48e-6, stop = 52e-6, step = "
                                                 "2e-6 }\n"))
    d = load_device(path)
    assert len(d.grid("edge_shift_m")) == 5 and d.grid("height_m") == (4.8e-05, 5e-05, 5.2e-05)
    path.write_text(SOI50.replace("[process]\n", "[process]\nheight_m = { start = 0.0, stop = 52e-6, step = 2e-6 }\n"))
    with pytest.raises(DeviceError, match=r"\[process\] height_m.start = 0.0 is not allowed: it must be a finite "
                                          r"number in \[1e-7, 0.001\] m"):
        load_device(path)
