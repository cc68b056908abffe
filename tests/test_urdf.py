"""URDF reading and validation: every error path, and a fuzz of the loader."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

import robodyn as rd
from robodyn import arms
from robodyn.urdf import check_inertia, example_robot_names, parse_urdf

LINK = (
    '<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" '
    'ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>'
)
JOINT = (
    '<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>'
    '<axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
)


def robot(links=None, joints=None, name="r"):
    links = links if links is not None else [dict(name="base"), dict(name="l1")]
    joints = joints if joints is not None else [dict(name="j1", parent="base", child="l1")]
    body = "".join(
        LINK.format(**{"mass": 1.0, "ixx": 0.1, "ixy": 0.0, "iyy": 0.1, "izz": 0.1, **link})
        for link in links
    )
    body += "".join(
        JOINT.format(**{"type": "revolute", "axis": "0 0 1", **joint}) for joint in joints
    )
    return f'<robot name="{name}">{body}</robot>'


def test_minimal_robot_loads():
    arm = rd.from_urdf_string(robot())
    assert (arm.name, arm.n, arm.joint_names) == ("r", 1, ["j1"])


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        ("", rd.URDFError, "is empty"),
        ("<robot name='x'><link name='a'>", rd.URDFError, "not well-formed XML"),
        ("garbage", rd.URDFError, "not well-formed XML"),
        (
            "<html><body/></html>",
            rd.URDFError,
            r"not a URDF: expected a <robot> root element, "
            r"got <html>",
        ),
        ("<robot><link name='a'/></robot>", rd.URDFError, "<robot> has no name"),
        ("<robot name='x'/>", rd.URDFError, "defines no <link>"),
        (
            '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property '
            'name="a" value="1"/><link name="a"/></robot>',
            rd.URDFError,
            "xacro",
        ),
        (
            '<!DOCTYPE r [<!ENTITY big "x">]><robot name="x"><link name="&big;"/></robot>',
            rd.URDFError,
            "entities",
        ),
        (
            '<!DOCTYPE r [<!ENTITY ext SYSTEM "file:///etc/passwd">]><robot name="x">'
            '<link name="a">&ext;</link></robot>',
            rd.URDFError,
            "entities",
        ),
    ],
)
def test_unusable_documents_are_rejected(text, error, match):
    with pytest.raises(error, match=match):
        rd.from_urdf_string(text)


def test_non_text_is_rejected():
    with pytest.raises(rd.URDFError, match="expected URDF text .str or bytes., got int"):
        rd.from_urdf_string(42)


def test_bytes_with_an_encoding_declaration_load():
    text = arms.elbow_urdf().encode("utf-8")
    assert rd.from_urdf_string(text).n == 2


@pytest.mark.parametrize(
    ("links", "joints", "match"),
    [
        ([dict(name="base"), dict(name="base")], [], "link 'base' is defined twice"),
        (
            None,
            [dict(name="j1", parent="base", child="ghost")],
            "joint 'j1' names child link 'ghost', which the URDF does not define; links: base, l1",
        ),
        (None, [dict(name="j1", parent="nowhere", child="l1")], "parent link 'nowhere'"),
        (
            None,
            [dict(name="j1", parent="base", child="l1", type="planar")],
            "type 'planar': robodyn models fixed-base manipulators; valid joint types are revolute",
        ),
        (None, [dict(name="j1", parent="base", child="l1", type="floating")], "fixed-base"),
        (
            None,
            [dict(name="j1", parent="base", child="l1", type="hinge")],
            "joint 'j1' has type 'hinge'; valid joint types",
        ),
        (None, [dict(name="j1", parent="base", child="l1", axis="0 0 0")], "zero length"),
        (
            None,
            [dict(name="j1", parent="base", child="l1", axis="0 nan 1")],
            "expected 3 finite numbers",
        ),
        (None, [dict(name="j1", parent="base", child="l1", axis="0 1")], "expected 3 finite"),
        (None, [dict(name="j1", parent="l1", child="l1")], "connects link 'l1' to itself"),
        (
            [dict(name="base"), dict(name="l1"), dict(name="l2")],
            [dict(name="j1", parent="base", child="l2"), dict(name="j2", parent="l1", child="l2")],
            "link 'l2' is the child of two joints",
        ),
        (
            [dict(name="base"), dict(name="l1")],
            [],
            "exactly one root link; root links found: base, l1",
        ),
        (
            [dict(name="a"), dict(name="b")],
            [dict(name="j1", parent="a", child="b"), dict(name="j2", parent="b", child="a")],
            "the joints form a loop",
        ),
        (
            None,
            [
                dict(name="j1", parent="base", child="l1"),
                dict(name="j1", parent="base", child="l1"),
            ],
            "defined twice|child of two",
        ),
    ],
)
def test_inconsistent_models_are_rejected(links, joints, match):
    with pytest.raises(rd.URDFError, match=match):
        rd.from_urdf_string(robot(links, joints))


def test_joint_without_limits_is_rejected():
    text = robot().replace('<limit lower="-1" upper="1" effort="1" velocity="1"/>', "")
    with pytest.raises(rd.URDFError, match="joint 'j1' is revolute but has no <limit"):
        rd.from_urdf_string(text)


def test_limits_must_be_ordered():
    text = robot().replace('lower="-1" upper="1"', 'lower="1" upper="-1"')
    with pytest.raises(rd.URDFError, match="limit lower=1 is above upper=-1"):
        rd.from_urdf_string(text)


def test_limit_effort_is_required():
    text = robot().replace('effort="1" ', "")
    with pytest.raises(rd.URDFError, match="<limit> has no effort attribute"):
        rd.from_urdf_string(text)


def test_negative_friction_is_rejected():
    text = robot().replace("</joint>", '<dynamics damping="-0.1"/></joint>')
    with pytest.raises(rd.URDFError, match="must both be >= 0"):
        rd.from_urdf_string(text)


@pytest.mark.parametrize("mass", ["-1", "nan", "inf", "heavy"])
def test_negative_or_non_finite_mass_is_rejected(mass):
    match = f"link 'l1': (mass '{mass}' is not physical|<mass value='{mass}'> is not a number)"
    with pytest.raises(rd.InertiaError, match=match) as info:
        rd.from_urdf_string(robot([dict(name="base"), dict(name="l1", mass=mass)]))
    assert info.value.link == "l1"


def test_inertia_that_is_not_positive_semidefinite_is_rejected():
    links = [dict(name="base"), dict(name="l1", ixx=0.1, iyy=0.1, izz=0.1, ixy=0.5)]
    with pytest.raises(rd.InertiaError, match="link 'l1': inertia is not positive semi-definite"):
        rd.from_urdf_string(robot(links))


def test_inertia_breaking_the_triangle_inequality_is_rejected():
    links = [dict(name="base"), dict(name="l1", ixx=0.1, iyy=0.1, izz=0.5)]
    with pytest.raises(rd.InertiaError, match="triangle inequality.*validate_inertia=False"):
        rd.from_urdf_string(robot(links))


def test_validate_inertia_false_loads_a_non_physical_inertia():
    links = [dict(name="base"), dict(name="l1", ixx=0.1, iyy=0.1, izz=0.5)]
    assert rd.from_urdf_string(robot(links), validate_inertia=False).n == 1


def test_negative_mass_is_rejected_even_without_inertia_validation():
    links = [dict(name="base"), dict(name="l1", mass=-2)]
    with pytest.raises(rd.InertiaError, match="mass"):
        rd.from_urdf_string(robot(links), validate_inertia=False)


def test_the_world_welded_root_link_is_not_checked_for_inertia():
    links = [dict(name="base", ixx=0.0, iyy=0.0, izz=0.5), dict(name="l1")]
    assert rd.from_urdf_string(robot(links)).n == 1


def test_point_masses_with_zero_inertia_are_fine():
    links = [dict(name="base"), dict(name="l1", ixx=0, iyy=0, izz=0)]
    assert rd.from_urdf_string(robot(links)).n == 1


def test_check_inertia_accepts_a_rod_and_a_disk():
    check_inertia(np.diag([1.0, 1.0, 0.0]), "rod")
    check_inertia(np.diag([0.5, 0.5, 1.0]), "disk")


def test_parsed_urdf_keeps_joint_friction():
    parsed = parse_urdf(arms.elbow_urdf(damping=[0.1, 0.2], friction=0.3))
    assert [(j.name, j.damping, j.friction) for j in parsed.joints[:2]] == [
        ("theta1", 0.1, 0.3),
        ("theta2", 0.2, 0.3),
    ]
    with pytest.raises(rd.URDFError, match="has no joint 'nope'"):
        parsed.joint("nope")


def test_every_example_robot_loads_or_names_its_non_physical_link():
    """Published URDFs: each loads; those with non-physical moving inertias say which link;
    those without a moving joint (a quadrotor's body: no manipulator) say so, and are indeed
    built with n = 0 by rd.Manipulator, which does not refuse them."""
    refused = []
    for name in example_robot_names():
        try:
            rd.load(name)
        except rd.InertiaError as err:
            assert err.link in str(err)
            assert rd.load(name, validate_inertia=False).name == name
        except rd.URDFError as err:
            assert f"{name} has no moving joint: robodyn models manipulators" in str(err)
            text = rd.urdf.example_robot_path(name).read_bytes()
            assert rd.Manipulator(text, validate_inertia=False).n == 0
            refused.append(name)
    assert len(refused) < len(example_robot_names()) / 10, refused


# --- fuzz ----------------------------------------------------------------------------------

SEED_URDFS = [arms.elbow_urdf(), arms.polar_urdf(), arms.cylindrical_urdf()]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**6), 10**6).map(str),
    st.sampled_from(["", " ", "1 2", "1 2 3 4", "nan nan nan", "-0", "1e400", "x", "0 0 0"]),
    st.text(max_size=8),
)


def _check(text):
    try:
        arm = rd.from_urdf_string(text)
    except rd.RobodynError as err:
        message = str(err)
        assert not re.search(r"\.(cpp|hpp|hxx)\b|/project/", message), message
        return None
    q = np.zeros(arm.n)
    assert np.all(np.isfinite(arm.M(q)))
    return arm


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(SEED_URDFS), data=st.data())
@pytest.mark.slow
def test_fuzz_random_attribute_values_load_or_raise_robodyn_error(seed, data):
    root = etree.fromstring(seed.encode())
    elements = [el for el in root.iter() if isinstance(el.tag, str) and el.attrib]
    for _ in range(data.draw(st.integers(1, 4))):
        el = data.draw(st.sampled_from(elements))
        attr = data.draw(st.sampled_from(sorted(el.attrib)))
        value = data.draw(NUMBERS)
        try:
            el.set(attr, value)
        except ValueError:  # lxml refuses control characters in attribute values
            continue
    _check(etree.tostring(root, encoding="unicode"))


@settings(max_examples=200, deadline=None)
@given(seed=st.sampled_from(SEED_URDFS), cut=st.floats(0, 1))
def test_fuzz_truncated_files_load_or_raise_robodyn_error(seed, cut):
    _check(seed[: int(cut * len(seed))])


@settings(max_examples=200, deadline=None)
@given(seed=st.sampled_from(SEED_URDFS), data=st.data())
def test_fuzz_removed_or_duplicated_elements_load_or_raise_robodyn_error(seed, data):
    root = etree.fromstring(seed.encode())
    for _ in range(data.draw(st.integers(1, 3))):
        elements = [el for el in root.iter() if isinstance(el.tag, str) and el is not root]
        if not elements:
            break
        el = data.draw(st.sampled_from(elements))
        if data.draw(st.booleans()):
            el.getparent().remove(el)
        else:
            el.getparent().append(etree.fromstring(etree.tostring(el)))
    _check(etree.tostring(root, encoding="unicode"))


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=200))
def test_fuzz_arbitrary_text_loads_or_raises_robodyn_error(text):
    _check(text)
    _check("<robot name='x'>" + text)


def test_pinocchio_parser_errors_are_translated_without_cpp_paths(capfd):
    text = robot().replace("</joint>", '<calibration rising="x"/></joint>')
    with pytest.raises(
        rd.URDFError,
        match=r"Pinocchio cannot build robot 'r': rising value "
        r"\(x\) is not a valid float",
    ) as info:
        rd.from_urdf_string(text)
    assert ".cpp" not in str(info.value) and "/project/" not in str(info.value)
    assert capfd.readouterr().err == ""  # urdfdom's own printout is captured, not shown


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (('<link name="l1">', "<link>"), "a <link> has no name attribute"),
        (('<joint name="j1"', "<joint"), "a <joint> has no name attribute"),
        (('<parent link="base"/>', ""), "joint 'j1' has no <parent link=...>"),
        (('<mass value="1.0"/>', ""), "link 'base': <inertial> has no <mass value=...>"),
        (
            ('<inertia ixx="0.1" ixy="0.0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>', ""),
            "link 'base': <inertial> has no <inertia",
        ),
        (('effort="1"', 'effort="-1"'), "joint 'j1': limit effort must be >= 0"),
        (
            ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 1"/><origin xyz="1 2"/>'),
            r"joint 'j1': <origin xyz='1 2'> expected 3 finite numbers",
        ),
    ],
)
def test_incomplete_elements_are_named(edit, match):
    old, new = edit
    text = robot()
    assert old in text
    with pytest.raises(rd.URDFError, match=match):
        rd.from_urdf_string(text.replace(old, new, 1))


def test_links_on_a_loop_away_from_the_root_are_named():
    links = [dict(name="base"), dict(name="a"), dict(name="b")]
    joints = [dict(name="j1", parent="a", child="b"), dict(name="j2", parent="b", child="a")]
    with pytest.raises(rd.URDFError, match="links a, b are not connected to the root link 'base'"):
        rd.from_urdf_string(robot(links, joints))


# --- numbers as urdfdom reads them ------------------------------------------------------------

NUMBER_ALPHABET = "0123456789.eE+- \t\n_x１٣"


def _built_mass(text: str) -> float | None:
    """The mass Pinocchio's own parser gives link l1, or None when it refuses the URDF."""
    import pinocchio as pin

    from robodyn.urdf import captured_stderr

    with captured_stderr():
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError):
            return None
    return float(model.inertias[1].mass)


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(
        st.text(NUMBER_ALPHABET, min_size=1, max_size=8),
        st.floats(0, 1e3).map(repr),
        st.sampled_from(["1 ", "2.5\t", "1_0", "１", "٣", " 1", "\n3", "1e3", ".5", "5.", "+2"]),
    )
)
def test_masses_are_read_as_the_model_builder_reads_them_or_refused(raw):
    text = robot([dict(name="base"), dict(name="l1", mass=raw)])
    try:
        arm = rd.from_urdf_string(text)
    except rd.RobodynError:
        return  # refused: never a silent misreading
    built = _built_mass(text)
    assert built is not None and built == float(raw)
    assert arm.parameters()[0] == pytest.approx(built, rel=1e-15, abs=0)


@pytest.mark.parametrize("raw", ["1 ", "2.5\t", "1_0", "１", "0x10", "1,5", "inf", "nan", "1e"])
def test_numbers_python_reads_but_urdfdom_does_not_are_refused(raw):
    assert _built_mass(robot([dict(name="base"), dict(name="l1", mass=raw)])) in (0.0, None)
    with pytest.raises(rd.InertiaError, match="is not a number as URDF parsers read it"):
        rd.from_urdf_string(robot([dict(name="base"), dict(name="l1", mass=raw)]))


@pytest.mark.parametrize("axis", ["0 0 1_0", "0 0 １", "0 0 1x", "0,0,1"])
def test_vector_components_urdfdom_cannot_read_are_refused(axis):
    with pytest.raises(rd.URDFError, match="expected 3 finite numbers"):
        rd.from_urdf_string(robot(joints=[dict(name="j1", parent="base", child="l1", axis=axis)]))


@pytest.mark.parametrize("axis", ["0\t0 1", "0 0\n1", " 0  0 1 "])
def test_white_space_in_vectors_is_read_alike_by_robodyn_and_the_model(axis):
    """XML turns tabs and newlines in attributes into spaces, for robodyn's reader and for the
    XML it hands Pinocchio alike."""
    arm = rd.from_urdf_string(robot(joints=[dict(name="j1", parent="base", child="l1", axis=axis)]))
    np.testing.assert_array_equal(arm.model.joints[1].extract().shortname(), "JointModelRZ")


def test_any_complaint_of_the_model_builder_refuses_the_model():
    """A limit urdfdom cannot read would be zero in the model: robodyn says so instead."""
    text = robot().replace('lower="-1"', 'lower="-1 "')
    with pytest.raises(rd.URDFError, match=r"(lower value .* is not a valid float|expected 1)"):
        rd.from_urdf_string(text)


# --- sizes -------------------------------------------------------------------------------------


def _chain(links: int, kind: str) -> str:
    body = "".join(f'<link name="l{i}"/>' for i in range(links))
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind != "fixed" else ""
    body += "".join(
        f'<joint name="j{i}" type="{kind}"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<axis xyz="0 0 1"/>{limit}</joint>'
        for i in range(links - 1)
    )
    return f'<robot name="chain">{body}</robot>'


@pytest.mark.parametrize(
    ("links", "kind", "match"),
    [
        (5000, "fixed", "5000 links and 0 moving joints"),  # Pinocchio's parser segfaulted
        (601, "revolute", "601 links and 600 moving joints"),  # took 20 GB
    ],
)
def test_models_beyond_the_documented_size_are_refused_before_pinocchio_sees_them(
    links, kind, match
):
    with pytest.raises(rd.URDFError, match=f"{match}; robodyn loads at most 1000 links and 128"):
        rd.from_urdf_string(_chain(links, kind))


def test_the_largest_model_allowed_loads():
    arm = rd.from_urdf_string(_chain(129, "revolute"))
    assert arm.n == 128 and arm.M(np.zeros(128)).shape == (128, 128)


# --- faults named at once; mimic -----------------------------------------------------------------


def test_every_non_physical_link_is_named_in_one_error():
    links = [
        dict(name="base"),
        dict(name="l1", ixx=-1.0),
        dict(name="l2", ixx=0.01, iyy=0.01, izz=1.0),
    ]
    joints = [
        dict(name="j1", parent="base", child="l1"),
        dict(name="j2", parent="l1", child="l2"),
    ]
    with pytest.raises(rd.InertiaError, match="2 links have non-physical") as info:
        rd.from_urdf_string(robot(links, joints))
    assert info.value.links == ["l1", "l2"] and info.value.escapable
    assert "link 'l1'" in str(info.value) and "link 'l2'" in str(info.value)
    assert rd.from_urdf_string(robot(links, joints), validate_inertia=False).n == 2


def test_a_negative_mass_cannot_be_escaped():
    links = [dict(name="base"), dict(name="l1", mass=-1.0), dict(name="l2", ixx=-1.0)]
    joints = [dict(name="j1", parent="base", child="l1"), dict(name="j2", parent="l1", child="l2")]
    with pytest.raises(rd.InertiaError) as info:
        rd.from_urdf_string(robot(links, joints))
    assert info.value.links == ["l1", "l2"] and not info.value.escapable
    assert "validate_inertia=False" not in str(info.value)


def test_mimic_joints_are_loaded_as_independent_joints_with_a_warning():
    links = [dict(name="base"), dict(name="l1"), dict(name="l2")]
    joints = [dict(name="j1", parent="base", child="l1"), dict(name="j2", parent="l1", child="l2")]
    text = robot(links, joints).replace(
        "</joint></robot>", '<mimic joint="j1" multiplier="1"/></joint></robot>'
    )
    with pytest.warns(rd.RobodynWarning, match="joint j2 carries <mimic>, which robodyn ignores"):
        arm = rd.from_urdf_string(text)
    assert arm.n == 2


def test_a_radius_declaration_must_name_a_prismatic_joint():
    text = robot().replace(
        '<robot name="r">',
        '<robot name="r" xmlns:robodyn="urn:robodyn"><robodyn:radius joint="j1"/>',
    )
    with pytest.raises(rd.URDFError, match="must name a prismatic joint"):
        rd.from_urdf_string(text)
