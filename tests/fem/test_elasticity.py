"""Cubic-crystal elasticity: directional moduli, symmetry of the rotated tensor, beam-frame orientation,
and the refusal of constants and orientations that make no sense."""

import itertools
import math

import numpy as np
import pytest

import fem
from fem.elasticity import (CrystalOrientation, CubicCrystal, check_stiffness_voigt_Pa, directional_youngs_modulus_Pa,
                            isotropic_stiffness_voigt_Pa, miller_direction, miller_plane, rotate_stiffness_voigt,
                            tensor_to_voigt, voigt_to_tensor)

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

SI = CubicCrystal.silicon()


def rotation_about(axis, angle_rad):
    """Rows = the rotated frame's axes (Rodrigues), i.e. the frame turned by angle about axis."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return (np.eye(3) + math.sin(angle_rad) * K + (1 - math.cos(angle_rad)) * K @ K).T


def cubic_closed_form_E_Pa(crystal, n):
    """1/E = s11 − 2 (s11 − s12 − s44/2)(l²m² + m²n² + n²l²) (Nye), with the cubic compliances."""
    c11, c12, c44 = crystal.c11_Pa, crystal.c12_Pa, crystal.c44_Pa
    s11 = (c11 + c12) / ((c11 - c12) * (c11 + 2 * c12))
    s12 = -c12 / ((c11 - c12) * (c11 + 2 * c12))
    s44 = 1 / c44
    l, m, k = np.asarray(n, float) / np.linalg.norm(n)
    return 1 / (s11 - 2 * (s11 - s12 - s44 / 2) * (l * l * m * m + m * m * k * k + k * k * l * l))


@pytest.mark.parametrize(("direction", "E_GPa"), [("[100]", 130.2), ("[110]", 169.1), ("[111]", 187.9)])
def test_directional_moduli_of_silicon_from_the_rotated_tensor(direction, E_GPa):
    """Hopcroft et al. 2010 (Table) quote these to 0.1 GPa: 0.1 % covers their rounding (0.05 %)."""
    wafer = {"[100]": "(001)", "[110]": "(001)", "[111]": "(1-10)"}[direction]
    C_beam = CrystalOrientation(wafer, direction).to_beam_frame(SI.stiffness_voigt_Pa)
    E_beam = 1.0 / np.linalg.inv(C_beam)[0, 0]  # uniaxial stress along x of the beam frame
    assert E_beam == pytest.approx(E_GPa * 1e9, rel=1e-3)
    assert SI.youngs_modulus_Pa(direction) == pytest.approx(E_beam, rel=1e-12)


def test_directional_modulus_matches_the_cubic_closed_form():
    """Independent formula (no tensor rotation): agreement to round-off over random directions."""
    rng = np.random.default_rng(7)
    for n in rng.normal(size=(20, 3)):
        assert directional_youngs_modulus_Pa(SI.stiffness_voigt_Pa, n) == pytest.approx(
            cubic_closed_form_E_Pa(SI, n), rel=1e-12)


def test_cubic_tensor_is_unchanged_by_a_quarter_turn_about_001_but_not_by_an_eighth():
    C = SI.stiffness_voigt_Pa
    quarter = rotate_stiffness_voigt(C, rotation_about([0, 0, 1], math.pi / 2))
    assert np.abs(quarter - C).max() <= 1e-12 * np.abs(C).max()
    eighth = rotate_stiffness_voigt(C, rotation_about([0, 0, 1], math.pi / 4))
    assert np.abs(eighth - C).max() > 0.1 * np.abs(C).max()  # the test can fail: 45° is no cube symmetry
    three_fold = rotate_stiffness_voigt(C, rotation_about([1, 1, 1], 2 * math.pi / 3))
    assert np.abs(three_fold - C).max() <= 1e-12 * np.abs(C).max()


def test_youngs_modulus_is_the_same_for_every_direction_in_a_111_plane():
    """(111) silicon is transversely isotropic for E; the (001) plane is not (130 to 169 GPa)."""
    u, v = np.array([1, -1, 0]) / math.sqrt(2), np.array([1, 1, -2]) / math.sqrt(6)
    E = [SI.youngs_modulus_Pa(math.cos(t) * u + math.sin(t) * v) for t in np.linspace(0, math.pi, 13)]
    assert max(E) - min(E) <= 1e-12 * max(E)
    assert E[0] == pytest.approx(169.1e9, rel=1e-3)
    for direction in ("[1-10]", "[11-2]", "[01-1]", "[-211]"):
        assert CrystalOrientation("(111)", direction).to_beam_frame(SI.stiffness_voigt_Pa)[0, 0] == pytest.approx(
            CrystalOrientation("(111)", "[1-10]").to_beam_frame(SI.stiffness_voigt_Pa)[0, 0], rel=1e-12)
    E001 = [SI.youngs_modulus_Pa((math.cos(t), math.sin(t), 0)) for t in np.linspace(0, math.pi / 2, 7)]
    assert max(E001) / min(E001) > 1.29


def test_isotropic_stiffness_is_isotropic_with_its_E_and_nu():
    C = isotropic_stiffness_voigt_Pa(170e9, 0.28)
    assert C[0, 0] - C[0, 1] == pytest.approx(2 * C[3, 3], rel=1e-15)  # the cubic isotropic limit
    rng = np.random.default_rng(1)
    for axis, angle in zip(rng.normal(size=(5, 3)), rng.uniform(0, 6, 5)):
        R = rotation_about(axis, angle)
        assert np.abs(rotate_stiffness_voigt(C, R) - C).max() <= 1e-12 * C.max()
        assert directional_youngs_modulus_Pa(C, axis) == pytest.approx(170e9, rel=1e-12)
    S = np.linalg.inv(C)
    assert -S[0, 1] / S[0, 0] == pytest.approx(0.28, rel=1e-12)
    lam, mu = fem.Material(170e9, 0.28).lame_Pa
    assert C[0, 1] == lam and C[5, 5] == mu


def test_voigt_and_tensor_forms_round_trip_with_minor_and_major_symmetry():
    C = CrystalOrientation("(111)", "[1-10]").to_beam_frame(SI.stiffness_voigt_Pa)
    C4 = voigt_to_tensor(C)
    assert np.array_equal(tensor_to_voigt(C4), C)
    assert np.array_equal(C4, C4.transpose(1, 0, 2, 3)) and np.array_equal(C4, C4.transpose(0, 1, 3, 2))
    assert np.array_equal(C4, C4.transpose(2, 3, 0, 1))


def test_beam_frame_of_110_in_a_100_wafer():
    """x = [110]/√2, z = [001], y = z × x = [-110]/√2: C'11 = (c11 + c12)/2 + c44, C'66 = (c11 − c12)/2."""
    o = CrystalOrientation("(100)", "[110]")
    assert o.wafer_normal == (0, 0, 1) and o.lateral_direction == (-1, 1, 0)
    R = o.rotation
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-15) and np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
    assert np.allclose(np.cross(R[0], R[1]), R[2], atol=1e-15)  # right-handed: x × y = z
    C = o.to_beam_frame(SI.stiffness_voigt_Pa)
    c11, c12, c44 = SI.c11_Pa, SI.c12_Pa, SI.c44_Pa
    expected = {(0, 0): (c11 + c12) / 2 + c44, (0, 1): (c11 + c12) / 2 - c44, (0, 2): c12, (2, 2): c11,
                (3, 3): c44, (4, 4): c44, (5, 5): (c11 - c12) / 2}
    for (i, j), value in expected.items():
        assert C[i, j] == pytest.approx(value, rel=1e-12)
    off = np.abs(C[:3, 3:]).max() + np.abs(C[3:, 3:] - np.diag(np.diag(C[3:, 3:]))).max()
    assert off <= 1e-12 * C.max()  # orthotropic in this frame: no normal-shear coupling


def test_111_wafer_frame_has_normal_shear_coupling():
    """The kernel tests use this orientation because its couplings (C14, C56 ≈ 13.5 GPa) are non-zero."""
    C = CrystalOrientation("(111)", "[1-10]").to_beam_frame(SI.stiffness_voigt_Pa)
    assert abs(C[0, 3]) > 1e10 and abs(C[4, 5]) > 1e10
    assert abs(SI.c11_Pa - SI.c12_Pa - 2 * SI.c44_Pa) / math.sqrt(18) == pytest.approx(abs(C[0, 3]), rel=1e-12)


def test_a_direction_in_several_family_planes_gives_one_stiffness_up_to_the_lateral_mirror():
    """When the plane as written does not contain the beam, a family member is picked as the wafer normal:
    every member containing the beam must then give the same beam-frame stiffness, up to y -> -y, for a
    generic cubic crystal (not only silicon's constants). (As written, the plane is used as given.)"""
    crystal = CubicCrystal(3.0e11, 1.1e11, 0.7e11)
    mirror = np.diag([1.0, -1.0, 1.0])
    checked = 0
    for plane in ("(100)", "(110)", "(111)"):
        h = miller_plane(plane)
        members = {tuple(s * i for s, i in zip(sg, p)) for p in itertools.permutations(h)
                   for sg in itertools.product((1, -1), repeat=3)}
        for d in itertools.product(range(-2, 3), repeat=3):
            text = "[" + " ".join(map(str, d)) + "]"
            if not any(d) or np.dot(h, d) == 0 or all(np.dot(n, d) != 0 for n in members):
                continue
            try:
                chosen = CrystalOrientation(plane, text).to_beam_frame(crystal.stiffness_voigt_Pa)
            except fem.FemInputError as err:
                assert "orient the crystal differently" in str(err)
                continue
            for n in (n for n in members if np.dot(n, d) == 0):
                C4 = voigt_to_tensor(CrystalOrientation("(" + " ".join(map(str, n)) + ")", text)
                                     .to_beam_frame(crystal.stiffness_voigt_Pa))
                mirrored = tensor_to_voigt(np.einsum("ia,jb,kc,ld,abcd->ijkl", mirror, mirror, mirror, mirror, C4))
                assert min(np.abs(tensor_to_voigt(C4) - chosen).max(),
                           np.abs(mirrored - chosen).max()) <= 1e-9 * chosen.max(), (plane, text, n)
                checked += 1
    assert checked > 100


def test_wafer_normal_as_written_when_the_beam_lies_in_it():
    assert CrystalOrientation("(1-10)", "[001]").wafer_normal == (1, -1, 0)
    assert CrystalOrientation("(100)", "[100]").wafer_normal == (0, 0, 1)  # family member with the largest z
    assert CrystalOrientation("(100)", "[011]").wafer_normal == (1, 0, 0)


@pytest.mark.parametrize(("text", "expected"), [("[110]", (1, 1, 0)), ("[1-10]", (1, -1, 0)),
                                              (" [1 -1 0] ", (1, -1, 0)), ("[1,-1,0]", (1, -1, 0)),
                                              ("[1\u221210]", (1, -1, 0)), ("[10 -1 0]", (10, -1, 0)),
                                              ("[-1-1-2]", (-1, -1, -2))])
def test_miller_directions_parse(text, expected):
    assert miller_direction(text) == expected


@pytest.mark.parametrize("bad", ["110", "(110)", "[11]", "[1100]", "[a10]", "[000]", "[100 0 0]", "[1.5 0 0]", "[",
                                 "", 110, None, (1, 1, 0), "[" + "1 " * 40 + "]"])
def test_bad_beam_directions_are_refused_in_one_line(bad):
    with pytest.raises(fem.FemInputError, match="beam_direction must be a string of three integer Miller") as err:
        CrystalOrientation("(100)", bad)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("bad", ["100", "[100]", "(10)", "(000)", 100, "(1 0 0"])
def test_bad_wafer_orientations_are_refused_in_one_line(bad):
    with pytest.raises(fem.FemInputError, match="wafer_orientation must be a string of three integer Miller") as err:
        CrystalOrientation(bad, "[110]")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(("plane", "direction"), [("(100)", "[111]"), ("(111)", "[100]"), ("(110)", "[123]"),
                                                  ("(111)", "[124]")])
def test_directions_outside_the_wafer_plane_are_refused(plane, direction):
    with pytest.raises(fem.FemInputError, match=r"does not lie in the wafer plane.*e\.g\. '\[") as err:
        CrystalOrientation(plane, direction)
    assert "\n" not in str(err.value)
    assert direction in str(err.value) and plane in str(err.value)


def test_wafer_plane_names_its_family():
    """'(001)' with a beam along [001] is a (100) or (010) plane of the same {100} family."""
    assert CrystalOrientation("(001)", "[001]").wafer_normal in {(0, 1, 0), (1, 0, 0)}


def test_a_direction_whose_family_planes_orient_the_crystal_differently_must_name_its_plane():
    with pytest.raises(fem.FemInputError, match=r"orient the crystal differently.*wafer_orientation="):
        CrystalOrientation("(111)", "[1 2 3]")
    assert CrystalOrientation("(11-1)", "[1 2 3]").wafer_normal == (1, 1, -1)


@pytest.mark.parametrize(("constants", "message"), [
    ((165.7e9, 63.9e9, 0.0), r"c44_Pa > 0"),
    ((165.7e9, 63.9e9, -1e9), r"c44_Pa > 0"),
    ((63.9e9, 63.9e9, 79.6e9), r"c11_Pa - c12_Pa > 0"),
    ((100e9, 120e9, 79.6e9), r"c11_Pa - c12_Pa > 0"),
    ((100e9, -50e9, 79.6e9), r"c11_Pa \+ 2 c12_Pa > 0"),
    ((math.nan, 63.9e9, 79.6e9), r"c11_Pa must be a finite number in Pa"),
    ((165.7e9, math.inf, 79.6e9), r"c12_Pa must be a finite number in Pa"),
    ((165.7e9, 63.9e9, "79.6e9"), r"c44_Pa must be a real number in Pa"),
    ((True, 63.9e9, 79.6e9), r"c11_Pa must be a real number in Pa"),
    ((165.7e9, None, 79.6e9), r"c12_Pa must be a real number in Pa"),
])
def test_constants_that_are_not_positive_definite_or_not_numbers_are_refused(constants, message):
    with pytest.raises(fem.FemInputError, match=message) as err:
        CubicCrystal(*constants)
    assert "\n" not in str(err.value)


def test_negative_c12_inside_the_stability_range_is_accepted():
    C = CubicCrystal(100e9, -20e9, 30e9).stiffness_voigt_Pa
    assert np.linalg.eigvalsh(C).min() > 0


@pytest.mark.parametrize(("matrix", "message"), [
    (np.eye(5), r"must be a 6x6 Voigt matrix"),
    ("C", r"must be a 6x6 array of numbers"),
    (np.full((6, 6), np.nan), r"must have finite entries"),
    (np.eye(6) + np.triu(np.ones((6, 6)), 1), r"must be symmetric"),
    (-np.eye(6), r"must be positive definite"),
    (np.zeros((6, 6)), r"must be positive definite"),
])
def test_bad_stiffness_matrices_are_refused(matrix, message):
    with pytest.raises(fem.FemInputError, match=message) as err:
        check_stiffness_voigt_Pa(matrix)
    assert "\n" not in str(err.value)
    with pytest.raises(fem.FemInputError, match=message):
        fem.AnisotropicMaterial(matrix)


@pytest.mark.parametrize("direction", [(0, 0, 0), (1, np.nan, 0), (1, 0), "110", "[000]"])
def test_bad_directions_for_the_modulus_are_refused(direction):
    with pytest.raises(fem.FemInputError, match="direction must be"):
        SI.youngs_modulus_Pa(direction)


def test_isotropic_stiffness_refuses_bad_E_and_nu():
    with pytest.raises(fem.FemInputError, match="E_Pa must be a finite number > 0"):
        isotropic_stiffness_voigt_Pa(-1.0, 0.28)
    with pytest.raises(fem.FemInputError, match=r"poisson_ratio must be in the open range \(-1, 0.5\)"):
        isotropic_stiffness_voigt_Pa(170e9, 0.5)


def test_rotation_must_be_proper_and_orthonormal():
    with pytest.raises(fem.FemInputError, match="proper rotation"):
        rotate_stiffness_voigt(SI.stiffness_voigt_Pa, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(fem.FemInputError, match="proper rotation"):
        rotate_stiffness_voigt(SI.stiffness_voigt_Pa, 2 * np.eye(3))
