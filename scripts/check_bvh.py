#!/usr/bin/env python3
"""Check BVH files with an independent parser: the PyPI package `bvh` (module `bvh`, 0.3).

fba writes BVH files (crates/fba-formats/src/bvh); this script is how CI checks that a tool
other than our own reads them the same way. For every FILE it parses the text with `bvh.Bvh`,
prints one line

    FILE: joints=22 frames=24 frame_time=0.0333333 channels=132

and checks:

* always: the file holds as many frame lines as `Frames:` says, each with one value per
  channel (the sum of the CHANNELS counts), every value a finite number;
* expectations given on the command line (--joints, --frames, --frame-time, --channels; they
  apply to every FILE);
* expectations in a JSON sidecar FILE.json, if present (or required with --sidecar):
  {"joints": 22, "frames": 24, "frame_time": 0.0333333, "channels": 132,
   "joint_names": ["Hips", ...],
   "values": [[frame, "joint", "Xrotation", value], ...]}
  Numbers are compared exactly (as Python floats): fba writes shortest round-trip decimals,
  so the value the writer had is the value any correct parser reads.

Exit status: 0 when every check passes, 1 when one fails, 2 for bad arguments or an unreadable
file or sidecar, 3 when the `bvh` module is not installed (install it with
`python3 -m pip install bvh==0.3`).
"""

import argparse
import json
import math
import os
import sys

EXIT_MISMATCH = 1
EXIT_USAGE = 2
EXIT_NO_MODULE = 3


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Check BVH files with the independent PyPI parser `bvh`."
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="BVH files to check")
    p.add_argument("--joints", type=int, help="expected number of ROOT+JOINT entries")
    p.add_argument("--frames", type=int, help="expected frame count")
    p.add_argument("--frame-time", type=float, help="expected frame time, seconds")
    p.add_argument("--channels", type=int, help="expected channels per frame")
    p.add_argument(
        "--sidecar",
        action="store_true",
        help="require a FILE.json sidecar for every FILE (default: use it when present)",
    )
    return p.parse_args(argv)


def same(a, b):
    """Exact comparison of numbers (ints or floats)."""
    return float(a) == float(b)


def check_file(bvh_module, path, args):
    """Checks one file; returns a list of problems (empty when all is well)."""
    problems = []
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        print(f"{path}: cannot read: {e}", file=sys.stderr)
        sys.exit(EXIT_USAGE)
    try:
        doc = bvh_module.Bvh(text)
        names = doc.get_joints_names()
        nframes = doc.nframes
        frame_time = doc.frame_time
        channels = sum(len(doc.joint_channels(n)) for n in names)
    except Exception as e:  # the parser's own errors are of many kinds
        return [f"the bvh parser failed: {type(e).__name__}: {e}"]

    print(
        f"{path}: joints={len(names)} frames={nframes} frame_time={frame_time!r} "
        f"channels={channels}"
    )

    # The file's own consistency.
    if len(doc.frames) != nframes:
        problems.append(f"Frames: {nframes} but {len(doc.frames)} frame lines")
    for i, row in enumerate(doc.frames):
        if len(row) != channels:
            problems.append(f"frame {i} has {len(row)} values, expected {channels}")
            break
        try:
            if not all(math.isfinite(float(v)) for v in row):
                problems.append(f"frame {i} has a value that is not finite")
                break
        except ValueError as e:
            problems.append(f"frame {i}: {e}")
            break
    if not (math.isfinite(frame_time) and frame_time > 0):
        problems.append(f"frame time {frame_time!r} is not finite and positive")

    # Expectations: the command line, then the sidecar.
    expect = {
        "joints": args.joints,
        "frames": args.frames,
        "frame_time": args.frame_time,
        "channels": args.channels,
    }
    sidecar = path + ".json"
    side = None
    if os.path.exists(sidecar):
        try:
            with open(sidecar, encoding="utf-8") as f:
                side = json.load(f)
        except (OSError, ValueError) as e:
            print(f"{sidecar}: cannot read: {e}", file=sys.stderr)
            sys.exit(EXIT_USAGE)
    elif args.sidecar:
        print(f"{sidecar}: missing (--sidecar)", file=sys.stderr)
        sys.exit(EXIT_USAGE)
    if side is not None:
        for k in expect:
            if k in side:
                expect[k] = side[k]
    got = {
        "joints": len(names),
        "frames": nframes,
        "frame_time": frame_time,
        "channels": channels,
    }
    for k, want in expect.items():
        if want is not None and not same(got[k], want):
            problems.append(f"{k} is {got[k]!r}, expected {want!r}")

    if side is not None:
        if "joint_names" in side and list(side["joint_names"]) != names:
            problems.append(f"joint names are {names}, expected {side['joint_names']}")
        for entry in side.get("values", []):
            try:
                frame, joint, channel, want = entry
                value = doc.frame_joint_channel(int(frame), joint, channel)
            except Exception as e:
                problems.append(f"value {entry!r}: {type(e).__name__}: {e}")
                continue
            if not same(value, want):
                problems.append(
                    f"frame {frame} {joint} {channel} is {value!r}, expected {want!r}"
                )
        if side.get("values"):
            print(f"{path}: {len(side['values'])} channel values compared")
    return problems


def main(argv):
    args = parse_args(argv)
    try:
        import bvh as bvh_module
    except ImportError:
        print(
            "the Python module `bvh` is not installed: python3 -m pip install bvh==0.3",
            file=sys.stderr,
        )
        return EXIT_NO_MODULE
    failed = 0
    for path in args.files:
        problems = check_file(bvh_module, path, args)
        for p in problems:
            print(f"{path}: MISMATCH: {p}", file=sys.stderr)
        failed += bool(problems)
    n = len(args.files)
    print(f"check_bvh: {n - failed} of {n} files passed")
    return EXIT_MISMATCH if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
