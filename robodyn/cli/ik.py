"""robodyn ik ARM: inverse kinematics: joint positions that put a frame at a position (and
orientation).

Solve frame_pose(q, frame) = target for q within the joint limits (robodyn's inverse_kinematics:
Levenberg-Marquardt on SE(3) with restarts) and print q, the residual (position error
|p(q) - p| [m]; with --rpy also the orientation error, the angle of R(q)^T R [rad]) and whether
q is within the joint limits. --xyz alone asks for the position only; --rpy adds the
orientation as roll, pitch, yaw about the world's fixed x, y, z (URDF's convention:
R = Rz(yaw) Ry(pitch) Rx(roll)). --csv solves a file of targets, one a row (a header x,y,z and
optionally roll,pitch,yaw), and prints a CSV: q at full precision, the residuals, within_limits,
reached. Exit code 1 when some row was not reached.
"""

from __future__ import annotations

import argparse
import csv
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import check_block, check_path, refused
from robodyn.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_arm, load_arm
from robodyn.errors import InverseKinematicsError

#: The CSV's columns: a position, then optionally the orientation.
POSITION, ORIENTATION = ("x", "y", "z"), ("roll", "pitch", "yaw")
#: Slack of the limit check [rad or m] (the solver projects q onto the limits).
LIMIT_SLACK = 1e-12


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn ik."""
    add_arm(parser)
    parser.add_argument(
        "--xyz",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="the frame's target position in the world [m] (required: this or --csv)",
    )
    parser.add_argument(
        "--rpy",
        type=float,
        nargs=3,
        metavar=("R", "P", "Y"),
        help="with --xyz: the target orientation, roll pitch yaw [rad] about the world's x, y, z "
        "(default: position only)",
    )
    parser.add_argument("--frame", help="the frame to place (default: the tool, the last frame)")
    parser.add_argument(
        "--q0",
        type=float,
        nargs="+",
        metavar="Q",
        help="the seed (default: the middle of the joint limits); with --csv, every row's",
    )
    parser.add_argument(
        "--csv",
        metavar="TARGETS.csv",
        help="targets, one a row: columns x,y,z[,roll,pitch,yaw] under a header; prints a CSV "
        "(required: this or --xyz)",
    )
    parser.add_argument(
        "--follow",
        action="store_true",
        help="with --csv: seed each row with the previous row's answer (a path of nearby poses)",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=1e-10,
        metavar="TOL",
        help="the residual at which the solver stops, [m] and [rad] (default %(default)s)",
    )


def rpy_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """R = Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3) (URDF's fixed-axis roll, pitch, yaw)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def target(row: NDArray[np.float64]) -> NDArray[np.float64]:
    """A row x, y, z [, roll, pitch, yaw] as what inverse_kinematics takes: the position (3,)
    or the pose (4, 4)."""
    if row.size == 3:
        return row
    pose = np.eye(4)
    pose[:3, :3] = rpy_matrix(*row[3:])
    pose[:3, 3] = row[:3]
    return pose


def residual(arm: Any, q: NDArray[np.float64], goal: NDArray[np.float64], frame: Any) -> Any:
    """(position error [m], orientation error [rad] or None) of frame_pose(q, frame)."""
    pose = arm.frame_pose(q, frame)
    if goal.shape == (3,):
        return float(np.linalg.norm(pose[:3, 3] - goal)), None
    R = pose[:3, :3].T @ goal[:3, :3]
    sin = np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    angle = float(np.arctan2(sin, (np.trace(R) - 1) / 2))  # exact near 0, unlike arccos
    return float(np.linalg.norm(pose[:3, 3] - goal[:3, 3])), angle


def outside(arm: Any, q: NDArray[np.float64]) -> list[str]:
    """The joints whose q lies outside their limits."""
    lower, upper = arm.position_limits
    bad = (q < lower - LIMIT_SLACK) | (q > upper + LIMIT_SLACK)
    return [name for name, b in zip(arm.joint_names, bad) if b]


def read_targets(value: str) -> NDArray[np.float64]:
    """The rows of a targets CSV, shape (N, 3) or (N, 6).

    Raises:
        InputError: a folder, FIFO or device rather than a file (a FIFO would block the read
            forever), a file that cannot be read or is not UTF-8 text, no header
            x,y,z[,roll,pitch,yaw], no rows, or a bad number.
        FileNotFoundError: no such file.
    """
    path = check_path(value, "--csv")
    if path.exists() and not path.is_file():  # checked before opening: a FIFO blocks open()
        kind = "a folder" if path.is_dir() else "not a regular file"
        message = f"--csv {value} is {kind}; expected a CSV file of targets"
        raise refused("--csv", "a CSV file", kind, message)
    try:  # utf-8-sig: a spreadsheet's byte order mark is no part of the header
        with path.open(newline="", encoding="utf-8-sig") as stream:
            rows = [row for row in csv.reader(stream) if row]
    except UnicodeDecodeError as err:
        message = f"--csv {value} is not UTF-8 text ({err.reason} at byte {err.start})"
        raise refused("--csv", "a UTF-8 CSV file", "bytes that are not UTF-8", message) from err
    except PermissionError as err:
        message = f"--csv {value}: cannot read it (permission denied)"
        raise refused("--csv", "a readable CSV file", "permission denied", message) from err
    header = tuple(name.strip().lower() for name in rows[0]) if rows else ()
    if header not in (POSITION, POSITION + ORIENTATION):
        raise refused(
            "--csv",
            "a header x,y,z or x,y,z,roll,pitch,yaw",
            ",".join(header) or "an empty file",
            f"--csv {value}: the first row must be the header x,y,z or x,y,z,roll,pitch,yaw; "
            f"got {','.join(header)[:80] or 'an empty file'}",
        )
    if len(rows) < 2:
        raise refused("--csv", "one target a row", "a header only", f"--csv {value}: no targets")
    values = []
    for k, row in enumerate(rows[1:]):
        try:
            numbers = [float(text) for text in row]
        except ValueError:
            numbers = []
        if len(numbers) != len(header):
            raise refused(
                "--csv",
                f"{len(header)} numbers a row",
                ",".join(row)[:80],
                f"--csv {value}: target row {k} must be {len(header)} numbers "
                f"({','.join(header)}), got {','.join(row)[:80]!r}",
            )
        values.append(numbers)
    return check_block(values, f"--csv {value}", len(header))


def run(args: argparse.Namespace) -> int:
    if (args.xyz is None) == (args.csv is None):
        raise refused(
            "--xyz",
            "--xyz X Y Z or --csv TARGETS.csv",
            "both" if args.xyz is not None else "neither",
            "give the target as --xyz X Y Z [--rpy R P Y] or as --csv TARGETS.csv (one of them)",
        )
    if args.rpy is not None and args.xyz is None:
        raise refused(
            "--rpy", "--xyz X Y Z --rpy R P Y", "--rpy without --xyz", "--rpy needs --xyz"
        )
    if args.follow and args.csv is None:
        raise refused(
            "--follow",
            "--csv TARGETS.csv --follow",
            "--follow without --csv",
            "--follow seeds each row of --csv TARGETS.csv with the previous row's answer: "
            "it needs --csv",
        )
    arm = load_arm(args)
    q0 = None if args.q0 is None else arm.joints.vector(args.q0, "--q0")
    if args.csv is not None:
        return solve_rows(arm, args, read_targets(args.csv), q0)
    row = np.array(args.xyz + (args.rpy or []), dtype=np.float64)
    goal = target(check_block(row[None], "--xyz --rpy", row.size)[0])
    q = arm.inverse_kinematics(goal, q0, args.frame, tolerance=args.tolerance)
    position, angle = residual(arm, q, goal, args.frame)
    frame = args.frame or arm.tool
    what = "position and orientation" if angle is not None else "position only"
    print(f"{arm.name}: frame {frame!r}, target {what} (world axes)")
    print(f"{'q':<16}= [{', '.join(repr(float(v)) for v in q)}]")
    print(f"{'position error':<16}= {position:.3g} m (|p(q) - p_target|)")
    if angle is not None:
        print(f"{'rotation error':<16}= {angle:.3g} rad (angle of R(q)^T R_target)")
    bad = outside(arm, q)
    print(f"{'within limits':<16}= {'no: ' + ', '.join(bad) if bad else 'yes'}")
    return EXIT_OK


def solve_rows(arm: Any, args: argparse.Namespace, rows: NDArray[np.float64], q0: Any) -> int:
    """Solve each row, print the CSV; EXIT_CHECK_FAILED when some row was not reached."""
    writer = csv.writer(sys.stdout, lineterminator="\n")
    columns = ["row", *arm.joint_names, "position_error"]
    if rows.shape[1] == 6:
        columns.append("orientation_error")
    writer.writerow([*columns, "within_limits", "reached"])
    missed, seed = 0, q0
    for k, row in enumerate(rows):
        goal = target(row)
        try:
            q = arm.inverse_kinematics(goal, seed, args.frame, tolerance=args.tolerance)
            reached = True
        except InverseKinematicsError as err:
            q, reached = np.asarray(err.q, dtype=np.float64), False
            missed += 1
        if args.follow:
            seed = q
        position, angle = residual(arm, q, goal, args.frame)
        errors = [repr(position)] + ([] if angle is None else [repr(angle)])
        flags = ["no" if outside(arm, q) else "yes", "yes" if reached else "no"]
        writer.writerow([k, *(repr(float(v)) for v in q), *errors, *flags])
    return EXIT_CHECK_FAILED if missed else EXIT_OK
