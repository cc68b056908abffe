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
    """Published URDFs: each loads; those with non-physical moving inertias say which link."""
    for name in example_robot_names():
        try:
            rd.load(name)
        except rd.InertiaError as err:
            assert err.link in str(err)
            assert rd.load(name, validate_inertia=False).name == name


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
