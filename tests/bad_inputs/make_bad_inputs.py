"""Writes the broken files of this folder and `expected.json` (what each must fail with).

    python tests/bad_inputs/make_bad_inputs.py

Every file is derived from tests/data/arm_yup_cm.bvh (or a tiny database or glTF file written from
it) and is committed; the test tests/test_bad_inputs.py feeds each through the CLI and the Python API.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

HERE = Path(__file__).parent
GOOD = (HERE.parent / "data" / "arm_yup_cm.bvh").read_text()


def deep(depth: int) -> str:
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    for i in range(1, depth):
        text += f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    text += "}\n" * depth
    return text + "MOTION\nFrames: 1\nFrame Time: 0.1\n" + " ".join(["0"] * 3 * depth) + "\n"


def zero_bones(text: str) -> str:
    out = []
    for line in text.splitlines():
        out.append(line.split("OFFSET")[0] + "OFFSET 0 0 0" if "OFFSET" in line else line)
    return "\n".join(out) + "\n"


def broken_databases() -> dict[str, tuple[bytes, str, int | None]]:
    """A tiny database damaged four ways, each with what its error must say."""
    from posefield._core import FORMAT_VERSION

    database = tiny_database()
    header_version = b'format_version\\":%d' % FORMAT_VERSION
    newer = b'format_version\\":%d' % (FORMAT_VERSION + 1)
    return {
        "flipped_byte.pfdb": (flip(database, len(database) - 40), "checksum mismatch", None),
        "newer_version.pfdb": (database.replace(header_version, newer, 1), "newer posefield", None),
        "older_version.pfdb": (database.replace(header_version, b'format_version\\":1', 1), "older posefield", None),
        "truncated.pfdb": (database[: len(database) // 2], "truncated", None),
    }


def main() -> None:
    lines = GOOD.splitlines()
    motion_at = lines.index("MOTION")
    first_frame = motion_at + 3  # 0-based index of the first frame line
    frame = lines[first_frame].split()
    rng = random.Random(7)
    cases: dict[str, tuple[bytes, str, int | None]] = {
        "empty.bvh": (b"", "the file is empty", 1),
        "truncated.bvh": (GOOD[: len(GOOD) // 3].encode(), "file ends", None),
        "garbage.bvh": (b"this is not a motion file\nat all\n", "expected 'HIERARCHY', found 'this'", 1),
        "binary.bvh": (bytes(rng.randrange(256) for _ in range(600)), "expected 'HIERARCHY'", 1),
        "nan.bvh": (
            "\n".join([*lines[:first_frame], " ".join(["nan", *frame[1:]]), *lines[first_frame + 1 :]]).encode()
            + b"\n",
            "value 'nan' is not finite",
            first_frame + 1,
        ),
        "infinite.bvh": (
            "\n".join([*lines[:first_frame], " ".join([*frame[:-1], "inf"]), *lines[first_frame + 1 :]]).encode()
            + b"\n",
            "value 'inf' is not finite",
            first_frame + 1,
        ),
        "deep.bvh": (deep(1000).encode(), "more than 256 joints deep", None),
        "zero_bones.bvh": (zero_bones(GOOD).encode(), "every bone of the skeleton has zero length", None),
        "duplicate_names.bvh": (
            GOOD.replace("JOINT LeftHand", "JOINT RightHand").encode(),
            "duplicate joint name",
            None,
        ),
        "wrong_channel_count.bvh": (
            "\n".join([*lines[:first_frame], " ".join(frame[:-2]), *lines[first_frame + 1 :]]).encode() + b"\n",
            f"expected {len(frame)} values",
            first_frame + 1,
        ),
        "zero_frame_time.bvh": (
            GOOD.replace("Frame Time: 0.0333333", "Frame Time: 0").encode(),
            "frame time",
            motion_at + 3,
        ),
        "negative_frame_time.bvh": (
            GOOD.replace("Frame Time: 0.0333333", "Frame Time: -0.04").encode(),
            "frame time",
            motion_at + 3,
        ),
    }
    cases.update(broken_databases())
    cases.update(broken_gltf())
    expected = {}
    for name, (content, message, line) in sorted(cases.items()):
        (HERE / name).write_bytes(content)
        expected[name] = {"message": message, "line": line}
    (HERE / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")


def flip(data: bytes, at: int) -> bytes:
    return data[:at] + bytes([data[at] ^ 0x10]) + data[at + 1 :]


def broken_gltf() -> dict[str, tuple[bytes, str, int | None]]:
    """glTF files posefield wrote, each broken in one way."""
    import struct
    import sys

    import posefield

    sys.path.insert(0, str(HERE.parent))
    from conftest import glb_pack, glb_parts

    good = posefield.load_motion(HERE.parent / "data" / "arm_yup_cm.bvh").to_glb()
    document, binary = glb_parts(good)

    def edited(change) -> bytes:
        copy = json.loads(json.dumps(document))
        change(copy)
        return glb_pack(copy, binary)

    def nan_at(accessor: int) -> bytes:
        a = document["accessors"][accessor]
        at = document["bufferViews"][a["bufferView"]]["byteOffset"] + a.get("byteOffset", 0)
        return glb_pack(document, binary[:at] + struct.pack("<f", float("nan")) + binary[at + 4 :])

    bin_at = 20 + int.from_bytes(good[12:16], "little")  # the BIN chunk's length field
    declared = int.from_bytes(good[bin_at : bin_at + 4], "little") + 4096
    wrong_length = good[:bin_at] + declared.to_bytes(4, "little") + good[bin_at + 4 :]
    first_rotation = document["animations"][0]["samplers"][0]["output"]
    return {
        "truncated.glb": (good[: len(good) // 2], "truncated", None),
        "wrong_chunk_length.glb": (wrong_length, "wrong chunk length", None),
        "accessor_out_of_range.glb": (
            edited(lambda d: d["animations"][0]["samplers"][0].update(input=999)),
            "accessor 999 out of range",
            None,
        ),
        "skin_without_joints.glb": (edited(lambda d: d["skins"][0].update(joints=[])), "skin 0 has no joints", None),
        "nan_inverse_bind_matrix.glb": (nan_at(document["skins"][0]["inverseBindMatrices"]), "not finite", None),
        "nan_keyframe.glb": (nan_at(first_rotation), "not finite", None),
    }


def tiny_database() -> bytes:
    import tempfile

    from posefield.build import build_database

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "tiny.pfdb"
        build_database([HERE.parent / "data" / "arm_yup_cm.bvh"], out, progress=False)
        return out.read_bytes()


if __name__ == "__main__":
    main()
