"""Writes the tiny synthetic BVH files in this folder.

Each file is a simple T-posed character whose joint positions can be worked out by hand; the
expected values live in the tests (crates/posefield-core/tests/fk_synthetic.rs and
tests/test_motion.py), computed by hand, not by posefield. Run `python tests/data/make_synthetic.py`
to regenerate; the files are committed.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent

# (name, parent, offset in Y-up centimetres, end site or None), T-pose, parents first.
BODY = [
    ("Hips", None, (0, 0, 0), None),
    ("Spine", "Hips", (0, 10, 0), None),
    ("Neck", "Spine", (0, 40, 0), None),
    ("Head", "Neck", (0, 10, 0), (0, 20, 0)),
    ("RightShoulder", "Spine", (-5, 35, 0), None),
    ("RightArm", "RightShoulder", (-15, 0, 0), None),
    ("RightForeArm", "RightArm", (-30, 0, 0), None),
    ("RightHand", "RightForeArm", (-25, 0, 0), (-10, 0, 0)),
    ("LeftShoulder", "Spine", (5, 35, 0), None),
    ("LeftArm", "LeftShoulder", (15, 0, 0), None),
    ("LeftForeArm", "LeftArm", (30, 0, 0), None),
    ("LeftHand", "LeftForeArm", (25, 0, 0), (10, 0, 0)),
    ("RightUpLeg", "Hips", (-10, 0, 0), None),
    ("RightLeg", "RightUpLeg", (0, -45, 0), None),
    ("RightFoot", "RightLeg", (0, -40, 0), None),
    ("RightToeBase", "RightFoot", (0, -5, 12), (0, 0, 5)),
    ("LeftUpLeg", "Hips", (10, 0, 0), None),
    ("LeftLeg", "LeftUpLeg", (0, -45, 0), None),
    ("LeftFoot", "LeftLeg", (0, -40, 0), None),
    ("LeftToeBase", "LeftFoot", (0, -5, 12), (0, 0, 5)),
]

UNREAL = {
    "Hips": "pelvis",
    "Spine": "spine_01",
    "Neck": "neck_01",
    "Head": "head",
    "RightShoulder": "clavicle_r",
    "RightArm": "upperarm_r",
    "RightForeArm": "lowerarm_r",
    "RightHand": "hand_r",
    "LeftShoulder": "clavicle_l",
    "LeftArm": "upperarm_l",
    "LeftForeArm": "lowerarm_l",
    "LeftHand": "hand_l",
    "RightUpLeg": "thigh_r",
    "RightLeg": "calf_r",
    "RightFoot": "foot_r",
    "RightToeBase": "ball_r",
    "LeftUpLeg": "thigh_l",
    "LeftLeg": "calf_l",
    "LeftFoot": "foot_l",
    "LeftToeBase": "ball_l",
}

CC = {
    "Hips": "CC_Base_Hip",
    "Spine": "CC_Base_Waist",
    "Neck": "CC_Base_NeckTwist01",
    "Head": "CC_Base_Head",
    "RightShoulder": "CC_Base_R_Clavicle",
    "RightArm": "CC_Base_R_Upperarm",
    "RightForeArm": "CC_Base_R_Forearm",
    "RightHand": "CC_Base_R_Hand",
    "LeftShoulder": "CC_Base_L_Clavicle",
    "LeftArm": "CC_Base_L_Upperarm",
    "LeftForeArm": "CC_Base_L_Forearm",
    "LeftHand": "CC_Base_L_Hand",
    "RightUpLeg": "CC_Base_R_Thigh",
    "RightLeg": "CC_Base_R_Calf",
    "RightFoot": "CC_Base_R_Foot",
    "RightToeBase": "CC_Base_R_ToeBase",
    "LeftUpLeg": "CC_Base_L_Thigh",
    "LeftLeg": "CC_Base_L_Calf",
    "LeftFoot": "CC_Base_L_Foot",
    "LeftToeBase": "CC_Base_L_ToeBase",
}


def fmt(v: float) -> str:
    return f"{v:.12g}"


def hierarchy(joints, channels_of, scale=1.0, zup=False, nl="\n", indent="  "):
    """joints: list of (name, parent, offset, end). channels_of(name, is_root) -> channel names."""

    def conv(o):
        x, y, z = (c * scale for c in o)
        return (x, -z, y) if zup else (x, y, z)

    children = {}
    for name, parent, _, _ in joints:
        children.setdefault(parent, []).append(name)
    info = {name: (off, end) for name, _, off, end in joints}
    lines = ["HIERARCHY"]
    order = []

    def emit(name, depth):
        order.append(name)
        pad = indent * depth
        off, end = info[name]
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}{indent}OFFSET " + " ".join(fmt(c) for c in conv(off)))
        chans = channels_of(name, depth == 0)
        lines.append(f"{pad}{indent}CHANNELS {len(chans)} " + " ".join(chans))
        for child in children.get(name, []):
            emit(child, depth + 1)
        if end is not None:
            lines.extend(
                [
                    f"{pad}{indent}End Site",
                    f"{pad}{indent}{{",
                    f"{pad}{indent}{indent}OFFSET " + " ".join(fmt(c) for c in conv(end)),
                    f"{pad}{indent}}}",
                ]
            )
        lines.append(f"{pad}}}")

    emit(joints[0][0], 0)
    hierarchy.order = order  # file (depth-first) order of the joints, for writing frames
    return nl.join(lines) + nl


def motion(frames, nl="\n", frame_time="0.0333333", sep=" "):
    out = ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    out += [sep.join(fmt(v) if isinstance(v, (int, float)) else v for v in f) for f in frames]
    return nl.join(out) + nl


def renamed(mapping):
    return [(mapping[n], mapping.get(p) if p else None, o, e) for n, p, o, e in BODY]


def yup_cm_frames():
    """Root: Xposition Yposition Zposition Zrotation Xrotation Yrotation; others Z X Y."""
    names = [j[0] for j in BODY]

    def frame(root, **rot):
        values = list(root)
        for name in names[1:]:
            values += list(rot.get(name, (0, 0, 0)))
        return values

    return [
        frame((0, 90, 0, 0, 0, 0)),
        # hips moved and turned +90 about Y; right arm raised: Zrotation -90.
        frame((10, 90, 5, 0, 0, 90), RightArm=(-90, 0, 0)),
        # right forearm Z 90 then X 90 (order matters: R = Rz(90) Rx(90)).
        frame((0, 90, 0, 0, 0, 0), RightForeArm=(90, 90, 0)),
    ]


def write_yup_cm():
    def chans(name, root):
        return (["Xposition", "Yposition", "Zposition"] if root else []) + [
            "Zrotation",
            "Xrotation",
            "Yrotation",
        ]

    text = hierarchy(BODY, chans) + motion(yup_cm_frames())
    (HERE / "arm_yup_cm.bvh").write_text(text)
    # Same motion with CRLF, tabs and scientific notation.
    frames = [[f"{v:.4e}" if isinstance(v, (int, float)) and v else "0" for v in f] for f in yup_cm_frames()]
    text = hierarchy(BODY, chans, nl="\r\n", indent="\t") + motion(frames, nl="\r\n", sep="\t")
    (HERE / "arm_yup_cm_crlf.bvh").write_bytes(text.encode())


def write_zup_m():
    """Unreal names, Z-up, metres, every joint with 6 channels in X Y Z order, a static `root`
    above the pelvis and a twist helper under the right upper arm."""
    joints = [("root", None, (0, 0, 0), None)]
    joints += [(n, p or "root", o, e) for n, p, o, e in renamed(UNREAL)]
    joints.insert(8, ("upperarm_twist_01_r", "upperarm_r", (-10, 0, 0), (-5, 0, 0)))

    def chans(name, root):
        return ["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"]

    def conv(o):
        x, y, z = (c * 0.01 for c in o)
        return (x, -z, y)

    offsets = {n: conv(o) for n, _, o, _ in joints}
    text = hierarchy(joints, chans, scale=0.01, zup=True)
    order = hierarchy.order

    def frame(pelvis, spine=None, **rot):
        values = []
        for name in order:
            pos = offsets[name]
            if name == "pelvis":
                pos = pelvis
            if name == "spine_01" and spine is not None:
                pos = spine
            values += list(pos) + list(rot.get(name, (0, 0, 0)))
        return values

    frames = [
        frame((0, 0, 0.9)),
        # spine_01 position channel differs from its offset; lower arm turned 90 about Z (up).
        frame((0, 0, 0.9), spine=(0, 0, 0.12), lowerarm_r=(0, 0, 90)),
        # upper arm X 90 then Z 90: R = Rx(90) Rz(90).
        frame((0, 0, 0.9), upperarm_r=(90, 0, 90)),
    ]
    text += motion(frames)
    (HERE / "arm_zup_m.bvh").write_text(text)


def write_mixamo_inches():
    mapping = {n: f"mixamorig:{n}" for n, *_ in BODY}
    joints = renamed(mapping)
    joints.append(("mixamorig:HeadTop_End", "mixamorig:Head", (0, 18, 0), (0, 0, 0)))
    joints.append(("mixamorig:RightHandIndex1", "mixamorig:RightHand", (-5, 0, 0), (-3, 0, 0)))
    joints = [(n, p, o, None if n == "mixamorig:Head" else e) for n, p, o, e in joints]

    def chans(name, root):
        return (["Xposition", "Yposition", "Zposition"] if root else []) + [
            "Yrotation",
            "Xrotation",
            "Zrotation",
        ]

    n_values = 3 + 3 * len(joints)
    frame0 = [0, 90 / 2.54, 0] + [0] * (n_values - 3)
    text = hierarchy(joints, chans, scale=1 / 2.54) + motion([frame0])
    (HERE / "mixamo_inches.bvh").write_text(text)


def write_cc():
    joints = [("CC_Base_BoneRoot", None, (0, 0, 0), None)]
    for n, p, o, e in renamed(CC):
        joints.append((n, p or "CC_Base_BoneRoot", o, e))
    # The thighs hang off a pelvis joint; the spine off a waist, as Character Creator does.
    joints = [
        (n, "CC_Base_Pelvis" if n in ("CC_Base_R_Thigh", "CC_Base_L_Thigh") else p, o, e) for n, p, o, e in joints
    ]
    joints.insert(2, ("CC_Base_Pelvis", "CC_Base_Hip", (0, 0, 0), None))
    extra = [
        ("CC_Base_Spine01", "CC_Base_Waist", (0, 5, 0), None),
        ("CC_Base_R_UpperarmTwist01", "CC_Base_R_Upperarm", (-10, 0, 0), None),
        ("CC_Base_R_ElbowShareBone", "CC_Base_R_Forearm", (0, 0, 0), None),
    ]
    at = [n for n, *_ in joints].index("CC_Base_Waist") + 1
    joints.insert(at, extra[0])
    joints = [
        (n, "CC_Base_Spine01" if p == "CC_Base_Waist" and n != "CC_Base_Spine01" else p, o, e) for n, p, o, e in joints
    ]
    for name, parent, o, e in extra[1:]:
        joints.insert([n for n, *_ in joints].index(parent) + 1, (name, parent, o, e))

    def chans(name, root):
        position = ["Xposition", "Yposition", "Zposition"] if root or name == "CC_Base_Hip" else []
        return [*position, "Zrotation", "Xrotation", "Yrotation"]

    n_values = sum(len(chans(n, i == 0)) for i, (n, *_) in enumerate(joints))
    frame0 = [0, 0, 0, 0, 0, 0, 0, 90, 0] + [0] * (n_values - 9)
    text = hierarchy(joints, chans) + motion([frame0])
    (HERE / "cc_base.bvh").write_text(text)


if __name__ == "__main__":
    write_yup_cm()
    write_zup_m()
    write_mixamo_inches()
    write_cc()
