"""robodyn ik: every printed q checked by forward kinematics (frame_pose of the printed q is the
target to the printed residual), the orientation against Pinocchio's own roll-pitch-yaw, the
limits against the arm's, and its one-line errors."""

from __future__ import annotations

import csv
import io
import os
import re

import numpy as np
import pinocchio as pin
import pytest
from test_cli_errors import assert_one_line_error

import robodyn as rd
from robodyn.cli import main


def text(values):
    """Numbers as flags' words, at full precision."""
    return [repr(float(v)) for v in values]


def ik(capsys, *argv):
    """(exit code, stdout) of ``robodyn ik ...``."""
    code = main(["ik", *argv])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.out


def printed(out, label):
    """The number after ``label =`` (the first word)."""
    return float(re.search(rf"^{label}\s+= (\S+)", out, re.M).group(1))


def printed_q(out):
    return np.array(
        [float(v) for v in re.search(r"^q\s+= \[(.*)\]$", out, re.M).group(1).split(",")]
    )


def within(arm, q):
    lower, upper = arm.position_limits
    return bool(((q >= lower) & (q <= upper)).all())


def test_a_position_is_reached_to_the_printed_residual(capsys):
    arm = rd.load("elbow")
    target = np.array([0.9, 0.0, 1.1])
    code, out = ik(capsys, "elbow", "--xyz", *text(target))
    assert code == 0, out
    q = printed_q(out)
    error = np.linalg.norm(arm.frame_pose(q)[:3, 3] - target)
    assert error <= 1.001 * printed(out, "position error") + 1e-15
    assert printed(out, "position error") < 1e-9
    assert "rotation error" not in out  # a position only
    assert re.search(r"^within limits\s+= yes$", out, re.M) and within(arm, q)


def test_a_pose_of_ur5_matches_pinocchios_roll_pitch_yaw(capsys):
    arm = rd.load("ur5")
    rpy = np.array([0.3, -0.4, 1.2])
    q_true = np.array([0.4, -1.1, 1.3, -0.6, 0.9, 0.2])
    xyz = arm.frame_pose(q_true)[:3, 3]
    R = pin.rpy.rpyToMatrix(*rpy)  # the outside convention: R = Rz(yaw) Ry(pitch) Rx(roll)
    code, out = ik(capsys, "ur5", "--xyz", *text(xyz), "--rpy", *text(rpy))
    assert code == 0, out
    pose = arm.frame_pose(printed_q(out))
    assert np.linalg.norm(pose[:3, 3] - xyz) <= 1.001 * printed(out, "position error") + 1e-15
    angle = np.linalg.norm(pin.log3(pose[:3, :3].T @ R))
    assert angle <= 1.001 * printed(out, "rotation error") + 1e-15
    assert printed(out, "rotation error") < 1e-9


def test_the_seed_and_the_frame_are_used(capsys):
    arm = rd.load("elbow")
    frame = arm.frames[-2]  # not the tool
    target = arm.frame_pose([0.7, -0.9], frame)[:3, 3]
    code, out = ik(capsys, "elbow", "--xyz", *text(target), "--frame", frame, "--q0", "0.6", "-0.8")
    assert code == 0 and f"frame {frame!r}" in out
    q = printed_q(out)
    assert np.linalg.norm(arm.frame_pose(q, frame)[:3, 3] - target) < 1e-9
    # seeded next to one of the two elbow branches, the answer is that branch
    assert np.allclose(q, [0.7, -0.9], atol=1e-6)


def rows_of(out):
    return list(csv.DictReader(io.StringIO(out)))


def test_stacked_targets_from_a_csv(capsys, tmp_path):
    arm = rd.load("elbow")
    targets = [arm.frame_pose(q)[:3, 3] for q in ([0.2, -0.5], [0.4, -0.7], [0.6, -0.9])]
    path = tmp_path / "targets.csv"
    lines = ["x,y,z"] + [",".join(text(t)) for t in targets] + ["9,9,9"]
    path.write_text("\n".join(lines) + "\n")
    code, out = ik(capsys, "elbow", "--csv", str(path), "--follow")
    assert code == 1  # the last row is out of reach
    rows = rows_of(out)
    assert [r["reached"] for r in rows] == ["yes", "yes", "yes", "no"]
    for row, t in zip(rows, targets):
        q = np.array([float(row[j]) for j in arm.joint_names])
        assert np.linalg.norm(arm.frame_pose(q)[:3, 3] - t) == pytest.approx(
            float(row["position_error"]), rel=1e-6, abs=1e-15
        )
        assert float(row["position_error"]) < 1e-9 and row["within_limits"] == "yes"
    assert float(rows[3]["position_error"]) > 1.0  # how close the best attempt came


def test_stacked_poses_from_a_csv(capsys, tmp_path):
    arm = rd.load("ur5")
    poses = [(0.4, -1.1, 1.3, -0.6, 0.9, 0.2), (0.5, -1.0, 1.2, -0.5, 1.0, 0.3)]
    lines = ["x,y,z,roll,pitch,yaw"]
    for q in poses:
        T = arm.frame_pose(q)
        lines.append(",".join(text([*T[:3, 3], *pin.rpy.matrixToRpy(T[:3, :3])])))
    path = tmp_path / "poses.csv"
    path.write_text("\n".join(lines) + "\n")
    code, out = ik(capsys, "ur5", "--csv", str(path), "--q0", *map(str, poses[0]))
    assert code == 0, out
    for row, q_true in zip(rows_of(out), poses):
        q = np.array([float(row[j]) for j in arm.joint_names])
        T, goal = arm.frame_pose(q), arm.frame_pose(q_true)
        assert np.linalg.norm(T[:3, 3] - goal[:3, 3]) < 1e-9
        assert np.linalg.norm(pin.log3(T[:3, :3].T @ goal[:3, :3])) < 1e-9
        assert float(row["orientation_error"]) < 1e-9


@pytest.mark.parametrize(
    ("argv", "content", "message"),
    [
        (["--xyz", "1", "0", "1", "--csv", "t.csv"], None, "one of them"),
        ([], None, r"give the target as --xyz"),
        (["--csv", "t.csv"], "x,y\n1,2\n", "the first row must be the header x,y,z"),
        (["--csv", "t.csv"], "x,y,z\n1,a,2\n", "target row 0 must be 3 numbers"),
        (["--csv", "t.csv"], "x,y,z\n", "no targets"),
        (["--csv", "nowhere.csv"], None, "no file at 'nowhere.csv'"),
        (["--xyz", "1", "0", "1", "--q0", "1", "2", "3"], None, r"--q0 has shape \(3,\)"),
        (["--xyz", "1", "0", "nan"], None, "--xyz --rpy"),
        (["--xyz", "10", "0", "1"], None, "found no q reaching"),
        (["--xyz", "1", "0", "1", "--follow"], None, "--follow seeds .* it needs --csv"),
    ],
)
def test_ik_refuses_in_one_line(capsys, monkeypatch, tmp_path, argv, content, message):
    monkeypatch.chdir(tmp_path)
    if content is not None:
        (tmp_path / "t.csv").write_text(content)
    code = main(["ik", "elbow", *argv])
    assert_one_line_error(code, capsys.readouterr().err, message)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda path: path.mkdir(), r"--csv t.csv is a folder; expected a CSV file of targets"),
        (os.mkfifo, r"--csv t.csv is not a regular file; expected a CSV file of targets"),
        (lambda path: path.write_bytes(b"x,y,z\n\xff,0,1\n"), r"--csv t.csv is not UTF-8 text"),
    ],
    ids=["folder", "fifo", "not-utf8"],
)
def test_ik_refuses_a_csv_that_is_no_readable_file(capsys, monkeypatch, tmp_path, make, message):
    """A FIFO is refused before it is opened (opening it would wait for a writer forever)."""
    monkeypatch.chdir(tmp_path)
    make(tmp_path / "t.csv")
    code = main(["ik", "elbow", "--csv", "t.csv"])
    assert_one_line_error(code, capsys.readouterr().err, message)


def test_ik_reads_a_csv_with_a_byte_order_mark(capsys, tmp_path):
    """A spreadsheet's UTF-8 CSV (a byte order mark, CRLF line ends) solves as the plain one."""
    arm = rd.load("elbow")
    target = arm.frame_pose([0.2, -0.5])[:3, 3]
    plain, marked = tmp_path / "plain.csv", tmp_path / "marked.csv"
    plain.write_text("x,y,z\n" + ",".join(text(target)) + "\n")
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b"\n", b"\r\n"))
    code, out = ik(capsys, "elbow", "--csv", str(marked))
    assert code == 0, out
    assert ik(capsys, "elbow", "--csv", str(plain)) == (0, out)
    q = np.array([float(rows_of(out)[0][j]) for j in arm.joint_names])
    assert np.linalg.norm(arm.frame_pose(q)[:3, 3] - target) < 1e-9
