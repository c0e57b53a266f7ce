#!/usr/bin/env python3
"""Generate hrp4.urdf, our own HRP-4-class humanoid, from published figures.

Run from this folder: `python3 gen_hrp4_urdf.py > hrp4.urdf`. The URDF is the
artefact the code reads; this script is kept so that every number in it can be
traced to a figure or a ratio below. Standard library only.
"""

import math

H = 1.51  # standing height, m (HRP-4 datasheet)

# --- Segment lengths -------------------------------------------------------
# Winter's anthropometric ratios scaled to H, except the ankle height: the
# published F/T sensor sits 0.093 m above the sole *below* the ankle, which a
# human foot height (0.039 H = 0.059 m) cannot hold. We take ankle height
# 0.110 m and shorten thigh and shank in Winter's 0.245 : 0.246 proportion so
# that the leg (hip joint to sole) keeps the published 0.80 m.
LEG = 0.800
ANKLE_H = 0.110
THIGH = (LEG - ANKLE_H) * 0.245 / (0.245 + 0.246)
SHANK = (LEG - ANKLE_H) * 0.246 / (0.245 + 0.246)
HIP_Y = 0.09  # hip joint centres at +-0.09 m: feet +-0.09 m apart (published)
PELVIS_W = 0.191 * H  # pelvis breadth (Winter hip width), collision box only
HIP_DZ = 0.07  # hip joints below the pelvis frame
SHOULDER_Z = 0.818 * H  # Winter shoulder height
SHOULDER_HALF_W = 0.259 * H / 2.0
UPPER_ARM = 0.186 * H
FOREARM = 0.146 * H
HAND = 0.108 * H
CHEST_DZ = 0.10  # chest joints above the pelvis frame
NECK_Z = 1.30  # neck joints (about chin height, 0.870 H = 1.31)
HEAD_R = 0.10
SOLE_X, SOLE_Y, SOLE_Z = 0.24, 0.13, 0.04  # sole box
FT_FOOT_ABOVE_SOLE = 0.093
FT_HAND_BELOW_WRIST = 0.044
BODY_Z = LEG + HIP_DZ  # pelvis frame height when standing straight


def box_inertia(m, x, y, z):
    return (m * (y * y + z * z) / 12.0, m * (x * x + z * z) / 12.0, m * (x * x + y * y) / 12.0)


def cyl_inertia(m, r, h):
    """Solid cylinder along z."""
    i = m * (3.0 * r * r + h * h) / 12.0
    return (i, i, m * r * r / 2.0)


def sph_inertia(m, r):
    i = 0.4 * m * r * r
    return (i, i, i)


def f(v):
    s = "%.6f" % v
    s = s.rstrip("0").rstrip(".") if "." in s else s
    return "0" if s in ("-0", "") else s


def v3(a):
    return " ".join(f(x) for x in a)


out = []
total_mass = [0.0]
dof = []


def link(name, mass=None, com=(0, 0, 0), inertia=None, collisions=(), comment=None):
    if comment:
        out.append("  <!-- %s -->" % comment)
    out.append('  <link name="%s">' % name)
    if mass is not None:
        total_mass[0] += mass
        ixx, iyy, izz = inertia
        out.append("    <inertial>")
        out.append('      <origin xyz="%s" rpy="0 0 0"/>' % v3(com))
        out.append('      <mass value="%s"/>' % f(mass))
        out.append(
            '      <inertia ixx="%s" ixy="0" ixz="0" iyy="%s" iyz="0" izz="%s"/>'
            % ("%.6g" % ixx, "%.6g" % iyy, "%.6g" % izz)
        )
        out.append("    </inertial>")
    for kind, dims, xyz in collisions:
        out.append("    <collision>")
        out.append('      <origin xyz="%s" rpy="0 0 0"/>' % v3(xyz))
        if kind == "box":
            g = '<box size="%s"/>' % v3(dims)
        elif kind == "cyl":
            g = '<cylinder radius="%s" length="%s"/>' % (f(dims[0]), f(dims[1]))
        else:
            g = '<sphere radius="%s"/>' % f(dims[0])
        out.append("      <geometry>%s</geometry>" % g)
        out.append("    </collision>")
    out.append("  </link>")


def box_link(name, mass, size, center, extra=()):
    link(name, mass, center, box_inertia(mass, *size), [("box", size, center)] + list(extra))


def cyl_link(name, mass, r, h, center, extra=()):
    link(name, mass, center, cyl_inertia(mass, r, h), [("cyl", (r, h), center)] + list(extra))


AXES = {"Y": (0, 0, 1), "R": (1, 0, 0), "P": (0, 1, 0)}


def joint(name, parent, child, xyz, axis=None, lim=None, jtype="revolute", mimic=None):
    out.append('  <joint name="%s" type="%s">' % (name, jtype))
    out.append('    <parent link="%s"/>' % parent)
    out.append('    <child link="%s"/>' % child)
    out.append('    <origin xyz="%s" rpy="0 0 0"/>' % v3(xyz))
    if jtype != "fixed":
        lo, hi, vel, eff = lim
        out.append('    <axis xyz="%s"/>' % v3(axis))
        out.append(
            '    <limit lower="%s" upper="%s" velocity="%s" effort="%s"/>'
            % (f(math.radians(lo)), f(math.radians(hi)), f(vel), f(eff))
        )
        if mimic:
            out.append('    <mimic joint="%s" multiplier="%s" offset="0"/>' % mimic)
        else:
            dof.append(name)
    out.append("  </joint>")


def leg(side):
    s = 1.0 if side == "L" else -1.0
    p = side
    # Roll limits: positive roll moves the foot towards +y.
    roll = (-25.0, 45.0) if side == "L" else (-45.0, 25.0)
    joint(p + "_HIP_Y", "body", p + "_HIP_Y_LINK", (0, s * HIP_Y, -HIP_DZ), AXES["Y"], (-45, 45, 4.0, 60))
    cyl_link(p + "_HIP_Y_LINK", 0.6, 0.045, 0.06, (0, 0, 0.03))
    joint(p + "_HIP_R", p + "_HIP_Y_LINK", p + "_HIP_R_LINK", (0, 0, 0), AXES["R"], roll + (4.0, 120))
    box_link(p + "_HIP_R_LINK", 0.8, (0.09, 0.08, 0.08), (0, 0, 0))
    joint(p + "_HIP_P", p + "_HIP_R_LINK", p + "_HIP_P_LINK", (0, 0, 0), AXES["P"], (-125, 40, 4.0, 150))
    cyl_link(p + "_HIP_P_LINK", 2.6, 0.055, THIGH - 0.10, (0, 0, -THIGH / 2.0))
    joint(p + "_KNEE_P", p + "_HIP_P_LINK", p + "_KNEE_P_LINK", (0, 0, -THIGH), AXES["P"], (0, 150, 5.0, 150))
    cyl_link(p + "_KNEE_P_LINK", 1.6, 0.045, SHANK - 0.09, (0, 0, -SHANK / 2.0),
             [("sph", (0.05,), (0, 0, 0))])
    joint(p + "_ANKLE_P", p + "_KNEE_P_LINK", p + "_ANKLE_P_LINK", (0, 0, -SHANK), AXES["P"], (-75, 45, 5.0, 120))
    box_link(p + "_ANKLE_P_LINK", 0.4, (0.06, 0.06, 0.06), (0, 0, 0))
    joint(p + "_ANKLE_R", p + "_ANKLE_P_LINK", p + "_ANKLE_R_LINK", (0, 0, 0), AXES["R"], (-35, 35, 5.0, 90))
    # Foot: sole plate plus the F/T sensor housing between ankle and sole.
    sole_c = (0, 0, -ANKLE_H + SOLE_Z / 2.0)
    m_foot = 0.9
    link(p + "_ANKLE_R_LINK", m_foot, (0, 0, -ANKLE_H + 0.03), box_inertia(m_foot, SOLE_X, SOLE_Y, 0.06),
         [("box", (SOLE_X, SOLE_Y, SOLE_Z), sole_c), ("cyl", (0.04, 0.05), (0, 0, -0.035))])
    joint(p + "_SOLE", p + "_ANKLE_R_LINK", p.lower() + "_sole", (0, 0, -ANKLE_H), jtype="fixed")
    link(p.lower() + "_sole", comment="sole centre, z up (frame only)")
    joint(p + "_FSENSOR", p + "_ANKLE_R_LINK", p.lower() + "fsensor", (0, 0, -ANKLE_H + FT_FOOT_ABOVE_SOLE), jtype="fixed")
    link(p.lower() + "fsensor", comment="foot F/T sensor, %g m above the sole" % FT_FOOT_ABOVE_SOLE)


def arm(side):
    s = 1.0 if side == "L" else -1.0
    p = side
    roll = (-10.0, 100.0) if side == "L" else (-100.0, 10.0)
    joint(p + "_SHOULDER_P", "torso", p + "_SHOULDER_P_LINK",
          (0, s * SHOULDER_HALF_W, SHOULDER_Z - BODY_Z - CHEST_DZ), AXES["P"], (-170, 90, 4.0, 40))
    box_link(p + "_SHOULDER_P_LINK", 0.5, (0.07, 0.07, 0.07), (0, 0, 0))
    joint(p + "_SHOULDER_R", p + "_SHOULDER_P_LINK", p + "_SHOULDER_R_LINK", (0, 0, 0), AXES["R"], roll + (4.0, 40))
    cyl_link(p + "_SHOULDER_R_LINK", 0.5, 0.04, 0.08, (0, 0, -0.05))
    joint(p + "_SHOULDER_Y", p + "_SHOULDER_R_LINK", p + "_SHOULDER_Y_LINK", (0, 0, -0.10), AXES["Y"], (-120, 120, 4.0, 30))
    cyl_link(p + "_SHOULDER_Y_LINK", 0.9, 0.04, UPPER_ARM - 0.14, (0, 0, -(UPPER_ARM - 0.10) / 2.0))
    joint(p + "_ELBOW_P", p + "_SHOULDER_Y_LINK", p + "_ELBOW_P_LINK", (0, 0, -(UPPER_ARM - 0.10)), AXES["P"], (-140, 0, 4.0, 30),)
    cyl_link(p + "_ELBOW_P_LINK", 0.6, 0.035, 0.08, (0, 0, -0.05), [("sph", (0.04,), (0, 0, 0))])
    joint(p + "_WRIST_Y", p + "_ELBOW_P_LINK", p + "_WRIST_Y_LINK", (0, 0, -0.10), AXES["Y"], (-120, 120, 5.0, 10))
    cyl_link(p + "_WRIST_Y_LINK", 0.3, 0.03, FOREARM - 0.13, (0, 0, -(FOREARM - 0.10) / 2.0))
    joint(p + "_WRIST_P", p + "_WRIST_Y_LINK", p + "_WRIST_P_LINK", (0, 0, -(FOREARM - 0.10)), AXES["P"], (-90, 90, 5.0, 10))
    box_link(p + "_WRIST_P_LINK", 0.2, (0.04, 0.04, 0.04), (0, 0, 0))
    joint(p + "_WRIST_R", p + "_WRIST_P_LINK", p + "_WRIST_R_LINK", (0, 0, 0), AXES["R"], (-90, 90, 5.0, 10))
    if side == "R":
        # Palm between the sensor and the fingers, 0.108 H from wrist to fingertips.
        box_link(p + "_WRIST_R_LINK", 0.3, (0.07, 0.03, 0.06), (0, 0, -0.08))
    else:
        # The experiment replaces the left hand by a block: the wrist link carries
        # the sensor flange only; the block is a fixed link below.
        cyl_link(p + "_WRIST_R_LINK", 0.3, 0.03, 0.04, (0, 0, -0.025))
    joint(p + "_HSENSOR", p + "_WRIST_R_LINK", p.lower() + "hsensor", (0, 0, -FT_HAND_BELOW_WRIST), jtype="fixed")
    link(p.lower() + "hsensor", comment="hand F/T sensor, %g m below the wrist roll joint" % FT_HAND_BELOW_WRIST)
    hand_lim = (0, 70, 3.0, 2)
    if side == "R":
        joint(p + "_HAND_J0", p + "_WRIST_R_LINK", p + "_HAND_J0_LINK", (0.035, 0, -0.10), AXES["P"], hand_lim)
        box_link(p + "_HAND_J0_LINK", 0.1, (0.02, 0.02, 0.05), (0, 0, -0.025))
        joint(p + "_HAND_J1", p + "_WRIST_R_LINK", p + "_HAND_J1_LINK", (-0.01, 0, -0.11), AXES["P"], (-70, 0, 3.0, 2))
        box_link(p + "_HAND_J1_LINK", 0.08, (0.02, 0.05, 0.025), (0, 0, -0.0125))
        joint(p + "_HAND_J1_DIST", p + "_HAND_J1_LINK", p + "_HAND_J1_DIST_LINK", (0, 0, -0.025), AXES["P"],
              (-60, 0, 3.0, 2), mimic=(p + "_HAND_J1", "0.8"))
        box_link(p + "_HAND_J1_DIST_LINK", 0.05, (0.02, 0.05, 0.025), (0, 0, -0.0125))
        # Wiping pad held below the fingertips, 0.20 x 0.10 x 0.01.
        joint(p + "_HAND_PAD", p + "_WRIST_R_LINK", "r_hand_pad", (0, 0, -0.175), jtype="fixed")
        box_link("r_hand_pad", 0.1, (0.20, 0.10, 0.01), (0, 0, 0))
    else:
        joint(p + "_HAND_BLOCK", p + "_WRIST_R_LINK", "l_hand_block", (0, 0, -0.06), jtype="fixed")
        box_link("l_hand_block", 0.1, (0.075, 0.075, 0.02), (0, 0, 0))
        # Finger joints kept so the joint count and names match HRP-4; their links
        # sit folded inside the block and have no collision geometry.
        joint(p + "_HAND_J0", p + "_WRIST_R_LINK", p + "_HAND_J0_LINK", (0.02, 0, -0.055), AXES["P"], hand_lim)
        link(p + "_HAND_J0_LINK", 0.1, (0, 0, 0), box_inertia(0.1, 0.02, 0.02, 0.02))
        joint(p + "_HAND_J1", p + "_WRIST_R_LINK", p + "_HAND_J1_LINK", (-0.02, 0, -0.055), AXES["P"], (-70, 0, 3.0, 2))
        link(p + "_HAND_J1_LINK", 0.08, (0, 0, 0), box_inertia(0.08, 0.02, 0.02, 0.02))
        joint(p + "_HAND_J1_DIST", p + "_HAND_J1_LINK", p + "_HAND_J1_DIST_LINK", (0, 0, -0.005), AXES["P"],
              (-60, 0, 3.0, 2), mimic=(p + "_HAND_J1", "0.8"))
        link(p + "_HAND_J1_DIST_LINK", 0.05, (0, 0, 0), box_inertia(0.05, 0.02, 0.02, 0.02))


def body():
    # Pelvis: battery and hip actuators.
    box_link("body", 6.4, (0.16, PELVIS_W, 0.12), (0, 0, -0.01))
    joint("CHEST_P", "body", "CHEST_P_LINK", (0, 0, CHEST_DZ), AXES["P"], (-10, 60, 3.0, 150))
    cyl_link("CHEST_P_LINK", 0.5, 0.05, 0.05, (0, 0, 0))
    joint("CHEST_Y", "CHEST_P_LINK", "torso", (0, 0, 0), AXES["Y"], (-60, 60, 3.0, 100))
    # Torso: computer, shoulder actuators; CoM raised towards the shoulders.
    link("torso", TORSO_MASS, (-0.01, 0, TORSO_COM_Z), box_inertia(TORSO_MASS, 0.20, 0.30, 0.30),
         [("box", (0.20, 0.30, 0.30), (-0.01, 0, 0.165))])
    joint("NECK_Y", "torso", "NECK_Y_LINK", (0, 0, NECK_Z - BODY_Z - CHEST_DZ), AXES["Y"], (-80, 80, 4.0, 10))
    cyl_link("NECK_Y_LINK", 0.3, 0.03, 0.04, (0, 0, 0))
    joint("NECK_P", "NECK_Y_LINK", "head", (0, 0, 0), AXES["P"], (-30, 45, 4.0, 10))
    link("head", 1.5, (0, 0, H - NECK_Z - HEAD_R), sph_inertia(1.5, HEAD_R),
         [("sph", (HEAD_R,), (0, 0, H - NECK_Z - HEAD_R)), ("cyl", (0.03, 0.06), (0, 0, 0.03))])


TORSO_MASS = 9.24
TORSO_COM_Z = 0.08

body()
leg("R")
leg("L")
arm("R")
arm("L")

header = """<?xml version="1.0"?>
<!--
  hrp4.urdf: an HRP-4-CLASS humanoid written from published figures. NOT the
  manufacturer's model (which is proprietary): plausible, not exact.
  Generated by gen_hrp4_urdf.py beside this file; edit the script, not this file.

  Height 1.51 m (sole to top of head, straight legs), total mass %s kg.
  Frames: x forward, y left, z up at the zero posture; every joint frame is
  aligned with its parent at zero. The pelvis link `body` is the floating base.

  Actuated degrees of freedom: %d
    legs      6 + 6  HIP_Y, HIP_R, HIP_P, KNEE_P, ANKLE_P, ANKLE_R
    chest     2      CHEST_P, CHEST_Y
    neck      2      NECK_Y, NECK_P
    arms      7 + 7  SHOULDER_P, SHOULDER_R, SHOULDER_Y, ELBOW_P, WRIST_Y, WRIST_P, WRIST_R
    grippers  2 + 2  HAND_J0 (thumb), HAND_J1 (fingers)
  plus one mimic joint per hand (HAND_J1_DIST = 0.8 HAND_J1), not counted.

  Lengths: Winter's ratios scaled to H = 1.51 m (shoulder width 0.259 H, upper
  arm 0.186 H, forearm 0.146 H, hand 0.108 H, shoulder height 0.818 H), except
  the legs: leg length 0.80 m (published) with ankle height 0.110 m instead of
  Winter's 0.039 H, because the foot F/T sensor is published 0.093 m above the
  sole, below the ankle; thigh %s m and shank %s m keep Winter's 0.245 : 0.246.
  Hip joints +-0.09 m (published stance); pelvis box 0.191 H wide.
  Sole 0.24 x 0.13 m; F/T frames rfsensor/lfsensor 0.093 m above the sole,
  rhsensor/lhsensor 0.044 m below the wrist roll joint; left hand block
  75 x 75 x 20 mm centred 0.06 m below the wrist; right hand pad 0.20 x 0.10 m.
  Inertias: solid box / cylinder / sphere formulas about each link's CoM.
-->
<robot name="hrp4_class">""" % (f(total_mass[0]), len(dof), f(THIGH), f(SHANK))

print(header)
print("\n".join(out))
print("</robot>")
