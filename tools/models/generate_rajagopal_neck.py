#!/usr/bin/env python3
"""Generate the mmc full-body model `rajagopal_neck` from the OpenSim source models.

Run from the project root:

    python3 tools/models/generate_rajagopal_neck.py

Inputs (facts only, read from ../shared/data relative to the project root):
  seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim  the published pipeline's model (bodies, joints, limits,
                                                     85 MOVI-named markers)
  seed-models/Rajagopal2015_Halpe.osim               the same body with 22 Halpe-26 markers
  opensim-models/Models/Rajagopal/Rajagopal2016.osim the original Rajagopal model (only compared, for the README)
  keypoint-names/bml_movi_87.txt, halpe26.txt, pose2sim_skeletons_ids.txt   keypoint orders

Outputs (all deterministic; the script rewrites them byte for byte):
  models/rajagopal_neck/rajagopal_neck.urdf          the kinematic tree (Z-up world) with inertias, no visuals
  models/rajagopal_neck/rajagopal_neck.toml          model sidecar (locked coordinates, defaults, scale groups)
  models/rajagopal_neck/markers_{movi87,halpe26,body25b,coco17}.toml   marker sets on URDF links
  models/keypoints/{movi87,halpe26,body25b,coco17}.toml                 keypoint-set definitions
  models/rajagopal_neck/README.md                    provenance and the measured effect of every approximation
  tests/data/rajagopal_neck_fk_reference.txt         world marker positions by the exact OpenSim semantics

Python 3 standard library only (xml.etree, math, random).

Two forward-kinematics implementations live here and check each other:
  * `OsimModel.body_transforms`: the exact OpenSim/Simbody semantics of the .osim joints (CustomJoint with
    SimmSpline-coupled knee, PinJoint, UniversalJoint, WeldJoint), X_parent_child = X_PF * X_FM(q) * inv(X_BM);
  * `UrdfModel.link_transforms`: the standard URDF semantics of the generated joint list,
    child = parent * Origin(xyz, rpy) * Motion(axis, q), with mimic joints q_mimic = m * q + c.
"""

import math
import os
import random
import sys
import xml.etree.ElementTree as ET

# ----------------------------------------------------------------------------------------------------------------
# Paths
# ----------------------------------------------------------------------------------------------------------------

PROJECT_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA_REL = os.path.join("..", "shared", "data")  # relative to the project root, as the tests use it
SEED_REL = os.path.join(DATA_REL, "seed-models", "Rajagopal_Neck_mbl_movi_87_rev15.osim")
HALPE_REL = os.path.join(DATA_REL, "seed-models", "Rajagopal2015_Halpe.osim")
RAJ2016_REL = os.path.join(DATA_REL, "opensim-models", "Models", "Rajagopal", "Rajagopal2016.osim")
MOVI_NAMES_REL = os.path.join(DATA_REL, "keypoint-names", "bml_movi_87.txt")
HALPE_NAMES_REL = os.path.join(DATA_REL, "keypoint-names", "halpe26.txt")
P2S_IDS_REL = os.path.join(DATA_REL, "keypoint-names", "pose2sim_skeletons_ids.txt")
# Validation only: OpenSim's own body kinematics (Pose2Sim demo, LSTM model with walker_knee, IK .mot, body CSV)
P2S_OSIM_DIR_REL = os.path.join(DATA_REL, "pose2sim-demo", "batch_8de51c7", "Pose2Sim", "S00_Demo_BatchSession",
                                "S00_P00_SingleParticipant", "S00_P00_OpenSim")
P2S_LSTM_OSIM = "Model_Pose2Sim_LSTM_scaled.osim"
P2S_LSTM_MOT = "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot"
P2S_LSTM_CSV = "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.csv"

MODEL_NAME = "rajagopal_neck"
MODEL_DIR_REL = os.path.join("models", MODEL_NAME)
KEYPOINT_DIR_REL = os.path.join("models", "keypoints")
REFERENCE_REL = os.path.join("tests", "data", "rajagopal_neck_fk_reference.txt")


def project_path(rel):
    """Absolute path of a path given relative to the project root."""
    return os.path.normpath(os.path.join(PROJECT_ROOT, rel))


# ----------------------------------------------------------------------------------------------------------------
# Small 3-D math: 3x3 matrices as tuples of rows, vectors as 3-tuples, rigid transforms as (R, p)
# A transform a_from_b = (R, p) maps coordinates in b to coordinates in a: x_a = R x_b + p.
# ----------------------------------------------------------------------------------------------------------------

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
ZERO3 = (0.0, 0.0, 0.0)


def mat_mul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def mat_vec(a, v):
    return tuple(a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2] for i in range(3))


def transpose(a):
    return tuple(tuple(a[j][i] for j in range(3)) for i in range(3))


def vadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def vscale(s, a):
    return (s * a[0], s * a[1], s * a[2])


def vnorm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def normalized(a):
    n = vnorm(a)
    if n == 0.0:
        raise ValueError("zero-length axis")
    return (a[0] / n, a[1] / n, a[2] / n)


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return ((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c))


def rot_y(t):
    c, s = math.cos(t), math.sin(t)
    return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def rot_axis(axis, t):
    """Rotation by angle t about a unit axis (right hand). Principal axes (either sign) use the exact
    elementary matrices; any other axis uses Rodrigues' formula R = cI + s[a]x + (1-c) a a^T."""
    for k, f in ((0, rot_x), (1, rot_y), (2, rot_z)):
        others = [axis[j] for j in range(3) if j != k]
        if others == [0.0, 0.0] and abs(axis[k]) == 1.0:
            return f(t if axis[k] > 0 else -t)
    x, y, z = axis
    c, s = math.cos(t), math.sin(t)
    v = 1.0 - c
    return ((c + x * x * v, x * y * v - z * s, x * z * v + y * s),
            (y * x * v + z * s, c + y * y * v, y * z * v - x * s),
            (z * x * v - y * s, z * y * v + x * s, c + z * z * v))


def euler_body_xyz(a, b, c):
    """OpenSim frame orientation: body-fixed X-Y-Z Euler angles, R = Rx(a) Ry(b) Rz(c)."""
    return mat_mul(mat_mul(rot_x(a), rot_y(b)), rot_z(c))


def rpy_to_matrix(r, p, y):
    """URDF rpy (fixed-axis roll about X, then pitch about Y, then yaw about Z): R = Rz(y) Ry(p) Rx(r)."""
    return mat_mul(mat_mul(rot_z(y), rot_y(p)), rot_x(r))


def matrix_to_rpy(m):
    """Inverse of rpy_to_matrix, computed from the matrix entries (robust near pitch = +-90 deg)."""
    cp = math.hypot(m[0][0], m[1][0])
    pitch = math.atan2(-m[2][0], cp)
    if cp > 1e-9:
        roll = math.atan2(m[2][1], m[2][2])
        yaw = math.atan2(m[1][0], m[0][0])
    else:  # gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in roll
        yaw = 0.0
        roll = math.atan2(-m[1][2], m[1][1])
    back = rpy_to_matrix(roll, pitch, yaw)
    err = max(abs(back[i][j] - m[i][j]) for i in range(3) for j in range(3))
    assert err < 1e-14, "rpy round trip failed (%g)" % err
    return (roll, pitch, yaw)


def tf_mul(a, b):
    """Compose transforms: (a * b) maps b's child coordinates through b then a."""
    return (mat_mul(a[0], b[0]), vadd(mat_vec(a[0], b[1]), a[1]))


def tf_inv(a):
    rt = transpose(a[0])
    return (rt, vscale(-1.0, mat_vec(rt, a[1])))


def tf_apply(a, x):
    return vadd(mat_vec(a[0], x), a[1])


TF_IDENTITY = (IDENTITY, ZERO3)

# World (mmc, Z-up) from OpenSim ground (Y-up): Rx(+90 deg), written exactly (Y_osim -> Z_world, Z_osim -> -Y_world).
WORLD_FROM_OSIM_GROUND = (((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)), ZERO3)


# ----------------------------------------------------------------------------------------------------------------
# OpenSim functions
# ----------------------------------------------------------------------------------------------------------------

class LinearFunction:
    """OpenSim LinearFunction: coefficients (slope, intercept), f(x) = slope * x + intercept."""

    def __init__(self, slope, intercept):
        self.slope, self.intercept = slope, intercept

    def __call__(self, x):
        return self.slope * x + self.intercept


class ConstantFunction:
    """OpenSim Constant: f(x) = value (takes no coordinate)."""

    def __init__(self, value):
        self.value = value

    def __call__(self, x):
        return self.value


class MultiplierFunction:
    """OpenSim MultiplierFunction: f(x) = scale * g(x) (what OpenSim's scaling wraps joint translations in)."""

    def __init__(self, inner, scale):
        self.inner, self.scale = inner, scale

    def __call__(self, x):
        return self.scale * self.inner(x)


class CubicSpline:
    """Interpolating cubic spline through (x_i, y_i), evaluated piecewise as
        s(x) = y_k + b_k dx + (M_k / 2) dx^2 + (M_{k+1} - M_k) / (6 h_k) dx^3,   dx = x - x_k, h_k = x_{k+1} - x_k,
    where M are the second derivatives at the knots, found from the usual C2 continuity equations
        h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (D_i - D_{i-1}),  D_i = (y_{i+1} - y_i) / h_i,
    closed by one of two end conditions:
      'fmm'     (what OpenSim's SimmSpline uses; Forsythe, Malcolm & Moler, "Computer Methods for Mathematical
                 Computations", 1977, routine SPLINE): the third derivative of the spline in the first (last)
                 interval equals that of the cubic through the first (last) four knots, i.e.
                 (M_1 - M_0) / h_0 = 6 f[x_0, x_1, x_2, x_3]  (f[...] = divided difference), likewise at the end;
                 with three knots the third derivative is zero at both ends (a single parabola).
      'natural' M_0 = M_{n-1} = 0 (only used here to measure how much the choice matters).
    Outside [x_0, x_{n-1}] the spline is extended linearly with the end slopes, as SimmSpline does.
    With two knots it is the straight line through them."""

    def __init__(self, xs, ys, end="fmm"):
        if len(xs) != len(ys) or len(xs) < 2:
            raise ValueError("spline needs matching x and y with at least 2 points")
        if any(xs[i + 1] <= xs[i] for i in range(len(xs) - 1)):
            raise ValueError("spline x must be strictly increasing")
        self.x, self.y, self.end = list(xs), list(ys), end
        n = len(xs)
        h = [xs[i + 1] - xs[i] for i in range(n - 1)]
        slope = [(ys[i + 1] - ys[i]) / h[i] for i in range(n - 1)]
        if n == 2:
            self.m = [0.0, 0.0]
        else:
            # Tridiagonal system sub[i] M_{i-1} + diag[i] M_i + sup[i] M_{i+1} = rhs[i].
            sub, diag, sup, rhs = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
            for i in range(1, n - 1):
                sub[i], diag[i], sup[i] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
                rhs[i] = 6.0 * (slope[i] - slope[i - 1])
            if end == "natural":
                diag[0], rhs[0] = 1.0, 0.0
                diag[n - 1], rhs[n - 1] = 1.0, 0.0
            elif end == "fmm":
                if n >= 4:
                    third_lo = self._third_divided_difference(xs[0:4], ys[0:4])
                    third_hi = self._third_divided_difference(xs[n - 4:n], ys[n - 4:n])
                else:
                    third_lo = third_hi = 0.0
                # -M_0 + M_1 = 6 h_0 f3_lo  and  M_{n-2} - M_{n-1} = -6 h_{n-2} f3_hi (scaled by h to stay symmetric)
                diag[0], sup[0], rhs[0] = -h[0], h[0], 6.0 * h[0] * h[0] * third_lo
                sub[n - 1], diag[n - 1], rhs[n - 1] = h[n - 2], -h[n - 2], -6.0 * h[n - 2] * h[n - 2] * third_hi
            else:
                raise ValueError("unknown spline end condition " + end)
            self.m = self._solve_tridiagonal(sub, diag, sup, rhs)
        # First-derivative coefficient per interval, and the end slopes used for extrapolation.
        self.b = [slope[k] - h[k] * (2.0 * self.m[k] + self.m[k + 1]) / 6.0 for k in range(n - 1)]
        self.slope_hi = slope[n - 2] + h[n - 2] * (self.m[n - 2] + 2.0 * self.m[n - 1]) / 6.0
        self.h = h

    @staticmethod
    def _third_divided_difference(x, y):
        d1 = [(y[i + 1] - y[i]) / (x[i + 1] - x[i]) for i in range(3)]
        d2 = [(d1[i + 1] - d1[i]) / (x[i + 2] - x[i]) for i in range(2)]
        return (d2[1] - d2[0]) / (x[3] - x[0])

    @staticmethod
    def _solve_tridiagonal(sub, diag, sup, rhs):
        """Thomas algorithm (Gaussian elimination without pivoting, as in the FMM routine)."""
        n = len(diag)
        d, r = list(diag), list(rhs)
        for i in range(1, n):
            w = sub[i] / d[i - 1]
            d[i] -= w * sup[i - 1]
            r[i] -= w * r[i - 1]
        out = [0.0] * n
        out[n - 1] = r[n - 1] / d[n - 1]
        for i in range(n - 2, -1, -1):
            out[i] = (r[i] - sup[i] * out[i + 1]) / d[i]
        return out

    def __call__(self, t):
        x, y, n = self.x, self.y, len(self.x)
        if t < x[0]:
            return y[0] + (t - x[0]) * self.b[0]
        if t > x[n - 1]:
            return y[n - 1] + (t - x[n - 1]) * self.slope_hi
        if t == x[n - 1]:
            return y[n - 1]
        lo, hi = 0, n - 1  # binary search for k with x[k] <= t < x[k+1]
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if t < x[mid]:
                hi = mid
            else:
                lo = mid
        k = lo
        dx = t - x[k]
        return y[k] + dx * (self.b[k] + dx * (0.5 * self.m[k] + dx * (self.m[k + 1] - self.m[k]) / (6.0 * self.h[k])))


def parse_function(elem):
    """Build a callable from an OpenSim function element (LinearFunction, Constant, SimmSpline,
    MultiplierFunction). Anything else is an error: the generator must know every function it meets."""
    tag = elem.tag
    if tag == "LinearFunction":
        a, b = [float(v) for v in elem.findtext("coefficients").split()]
        return LinearFunction(a, b)
    if tag == "Constant":
        return ConstantFunction(float(elem.findtext("value")))
    if tag == "SimmSpline":
        xs = [float(v) for v in elem.findtext("x").split()]
        ys = [float(v) for v in elem.findtext("y").split()]
        return CubicSpline(xs, ys, "fmm")
    if tag == "MultiplierFunction":
        inner = [c for c in elem.find("function")]
        assert len(inner) == 1
        return MultiplierFunction(parse_function(inner[0]), float(elem.findtext("scale")))
    raise ValueError("unsupported OpenSim function " + tag)


# ----------------------------------------------------------------------------------------------------------------
# OpenSim model (only what kinematics needs)
# ----------------------------------------------------------------------------------------------------------------

def floats(text):
    return tuple(float(v) for v in text.split())


class OsimModel:
    """Bodies, joints, coordinates, coupler constraints and markers of an OpenSim 4 .osim file."""

    def __init__(self, rel_path):
        self.rel_path = rel_path
        model = ET.parse(project_path(rel_path)).getroot().find("Model")
        self.bodies = {}  # name -> dict(mass, com, inertia (Ixx Iyy Izz Ixy Ixz Iyz))
        for b in model.find("BodySet/objects"):
            self.bodies[b.get("name")] = dict(mass=float(b.findtext("mass")), com=floats(b.findtext("mass_center")),
                                              inertia=floats(b.findtext("inertia")))
        self.joints = []  # in file order (which is topological for these models; checked below)
        self.coordinates = {}  # name -> dict(default, range, locked, joint)
        for j in model.find("JointSet/objects"):
            frames = {}
            for f in j.find("frames"):
                parent = f.findtext("socket_parent").split("/")[-1]
                frames[f.get("name")] = dict(body=parent, p=floats(f.findtext("translation")),
                                             euler=floats(f.findtext("orientation")))
            pf = frames[j.findtext("socket_parent_frame")]
            cf = frames[j.findtext("socket_child_frame")]
            joint = dict(name=j.get("name"), type=j.tag, parent=pf["body"], child=cf["body"],
                         p_PF=pf["p"], euler_PF=pf["euler"], R_PF=euler_body_xyz(*pf["euler"]),
                         p_BM=cf["p"], euler_BM=cf["euler"], R_BM=euler_body_xyz(*cf["euler"]),
                         coords=[], axes=[])
            for c in j.iter("Coordinate"):
                name = c.get("name")
                lo, hi = floats(c.findtext("range"))
                self.coordinates[name] = dict(default=float(c.findtext("default_value")), range=(lo, hi),
                                              locked=c.findtext("locked").strip() == "true", joint=joint["name"])
                joint["coords"].append(name)
            if j.tag == "CustomJoint":
                for ta in j.find("SpatialTransform"):
                    fn_elems = [e for e in ta if e.tag not in ("coordinates", "axis")]
                    assert len(fn_elems) == 1
                    coords = (ta.findtext("coordinates") or "").split()
                    joint["axes"].append(dict(name=ta.get("name"), coords=coords,
                                              axis=normalized(floats(ta.findtext("axis"))),
                                              func=parse_function(fn_elems[0]),
                                              func_tag=fn_elems[0].tag))
                assert [a["name"] for a in joint["axes"]] == ["rotation1", "rotation2", "rotation3",
                                                              "translation1", "translation2", "translation3"]
            elif j.tag not in ("PinJoint", "UniversalJoint", "WeldJoint"):
                raise ValueError("unsupported joint type " + j.tag)
            self.joints.append(joint)
        self.joint_of_child = {j["child"]: j for j in self.joints}
        known = {"ground"}
        for j in self.joints:
            assert j["parent"] in known, "joints are not in topological order"
            known.add(j["child"])
        self.couplers = []  # (dependent, independent, function)
        cs = model.find("ConstraintSet/objects")
        if cs is not None:
            for c in cs:
                assert c.tag == "CoordinateCouplerConstraint"
                fn = [e for e in c.find("coupled_coordinates_function")][0]
                self.couplers.append((c.findtext("dependent_coordinate_name").strip(),
                                      c.findtext("independent_coordinate_names").strip(), parse_function(fn)))
        self.markers = []  # in file order: dict(name, body, location, fixed)
        for mk in model.iter("Marker"):
            fixed = mk.findtext("fixed")
            self.markers.append(dict(name=mk.get("name"), body=mk.findtext("socket_parent_frame").split("/")[-1],
                                     location=floats(mk.findtext("location")),
                                     fixed=None if fixed is None else fixed.strip() == "true"))
        self.marker_by_name = {m["name"]: m for m in self.markers}

    def independent_coordinates(self):
        dependent = {d for d, _, _ in self.couplers}
        return [c for c in self.coordinates if c not in dependent]

    def full_coordinates(self, q):
        """Fill in coupled (dependent) coordinates from their independent ones."""
        full = dict(q)
        for dep, ind, fn in self.couplers:
            full[dep] = fn(full[ind])
        return full

    @staticmethod
    def joint_motion(joint, q):
        """X_FM(q) of one joint (Simbody semantics). CustomJoint: R = Rot(a1,f1) Rot(a2,f2) Rot(a3,f3)
        (successive, body-fixed), p = sum f_i a_i over the translation axes, expressed in F."""
        t = joint["type"]
        if t == "CustomJoint":
            r = IDENTITY
            p = ZERO3
            for ax in joint["axes"]:
                arg = q[ax["coords"][0]] if ax["coords"] else 0.0
                v = ax["func"](arg)
                if ax["name"].startswith("rotation"):
                    r = mat_mul(r, rot_axis(ax["axis"], v))
                else:
                    p = vadd(p, vscale(v, ax["axis"]))
            return (r, p)
        if t == "PinJoint":
            return (rot_z(q[joint["coords"][0]]), ZERO3)
        if t == "UniversalJoint":
            return (mat_mul(rot_x(q[joint["coords"][0]]), rot_y(q[joint["coords"][1]])), ZERO3)
        if t == "WeldJoint":
            return TF_IDENTITY
        raise ValueError(t)

    def parent_from_child(self, joint, q):
        """X_PB = X_PF * X_FM(q) * inv(X_BM)."""
        x_pf = (joint["R_PF"], joint["p_PF"])
        x_bm = (joint["R_BM"], joint["p_BM"])
        return tf_mul(tf_mul(x_pf, self.joint_motion(joint, q)), tf_inv(x_bm))

    def body_transforms(self, q, root="ground"):
        """root_from_body for root and every body below it (default: osim_ground_from_body for all bodies);
        q: independent coordinate values (missing ones = 0)."""
        full = {c: 0.0 for c in self.coordinates}
        full.update(q)
        full = self.full_coordinates(full)
        out = {root: TF_IDENTITY}
        for j in self.joints:
            if j["parent"] in out:
                out[j["child"]] = tf_mul(out[j["parent"]], self.parent_from_child(j, full))
        return out


# ----------------------------------------------------------------------------------------------------------------
# URDF model: joint list built from the OpenSim model, with its own forward kinematics
# ----------------------------------------------------------------------------------------------------------------

class UrdfJoint:
    def __init__(self, name, jtype, parent, child, origin, axis=None, limit=None, mimic=None):
        self.name, self.type, self.parent, self.child = name, jtype, parent, child
        self.origin = origin  # (R, p): parent_link_from_joint_frame
        self.axis = axis  # unit vector in the joint (= child link) frame
        self.limit = limit  # (lower, upper)
        self.mimic = mimic  # (joint name, multiplier, offset) or None


class UrdfModel:
    def __init__(self):
        self.links = []  # (name, inertial or None); inertial = (mass, com, inertia6)
        self.joints = []

    def add_link(self, name, inertial=None):
        assert name not in [l[0] for l in self.links]
        self.links.append((name, inertial))

    def independent_joints(self):
        return [j for j in self.joints if j.type != "fixed" and j.mimic is None]

    def link_transforms(self, q, root=None):
        """root_from_link for root and every link below it (default: world_from_link for all links):
        child = parent * Origin * Motion(axis, value)."""
        out = {root or self.links[0][0]: TF_IDENTITY}
        for j in self.joints:
            if j.parent not in out:
                continue
            if j.type == "fixed":
                motion = TF_IDENTITY
            else:
                if j.mimic is None:
                    v = q.get(j.name, 0.0)
                else:
                    # mimic of an independent joint (it may come later in the chain, e.g. knee translations);
                    # a 4th element is an exact coupling function, used only by knee_study to isolate effects
                    qm = q.get(j.mimic[0], 0.0)
                    v = j.mimic[3](qm) if len(j.mimic) > 3 else j.mimic[1] * qm + j.mimic[2]
                if j.type == "revolute":
                    motion = (rot_axis(j.axis, v), ZERO3)
                else:
                    motion = (IDENTITY, vscale(v, j.axis))
            out[j.child] = tf_mul(tf_mul(out[j.parent], j.origin), motion)
        return out


# The knee approximation: how the walker_knee's spline axes become URDF joints.
KNEE_FIT_RANGE_DEG = (0.0, 100.0)  # least-squares range of the linear fits
KNEE_FIT_SAMPLES = 1001
# Knee translations as mimic prismatic joints too: decided from the measured effect (knee_study, README): dropping
# them alone costs up to ~5.5 mm at the ankle over 0-70 deg; linear mimics reduce that to < 1 mm.
KNEE_MIMIC_TRANSLATIONS = True


def fit_through_origin(fn, lo, hi, n):
    """Least-squares slope m of f(q) ~ m q on n uniform samples of [lo, hi] (exact at q = 0 when f(0) = 0)."""
    qs = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    return sum(q * fn(q) for q in qs) / sum(q * q for q in qs)


def fit_affine(fn, lo, hi, n):
    """Least-squares (m, c) of f(q) ~ m q + c on n uniform samples of [lo, hi]."""
    qs = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    fs = [fn(q) for q in qs]
    mq, mf = sum(qs) / n, sum(fs) / n
    m = sum((q - mq) * (f - mf) for q, f in zip(qs, fs)) / sum((q - mq) ** 2 for q in qs)
    return m, mf - m * mq


def build_urdf(osim, dropped_bodies, knee_rot_fit="origin", knee_translations=KNEE_MIMIC_TRANSLATIONS,
               fit_range_deg=KNEE_FIT_RANGE_DEG):
    """Translate the OpenSim tree into a URDF joint list (README 'Conventions' and 'Body frames').

    dropped_bodies: bodies (and their joints) left out. knee_rot_fit / knee_translations: how spline-coupled
    rotation / translation axes become joints: "origin" (mimic m*q, written to the URDF), "affine" (m*q + c),
    "exact" (the spline itself; only for knee_study, not expressible in URDF), "none" / False (dropped).
    fit_range_deg: knee range of the least-squares fits.

    For a joint P -> B with offset frames F (in P) and M (in B):
      X_PB = X_PF X_FM(q) X_MB.  The URDF link of B is placed at M's origin with B's orientation
      (link B' = B translated by p_BM), so X_PB' = X_P'F X_FM(q) [R_MB, 0], where P' is the parent's link frame
      (X_P'F = [R_PF, p_PF - shift_P]).  X_FM(q) is a product of elementary motions (translations in F, then the
      body-fixed rotations); each becomes one URDF joint. The first joint carries X_P'F in its origin; the last
      carries the extra [R_MB, 0], and because Motion(a, q) [R_MB, 0] = [R_MB, 0] Motion(R_BM a, q), its axis is
      expressed as R_BM a.

    Returns (urdf, shifts, knee_info) where shifts[body] = p_BM (the move of that body's origin, in body axes).
    """
    urdf = UrdfModel()
    urdf.add_link("ground")
    urdf.add_link("ground_opensim")
    urdf.joints.append(UrdfJoint("ground_yup", "fixed", "ground", "ground_opensim",
                                 (rpy_to_matrix(math.pi / 2, 0.0, 0.0), ZERO3)))
    link_of = {"ground": "ground_opensim"}
    shifts = {"ground": ZERO3}
    knee_info = {}
    for j in osim.joints:
        child = j["child"]
        if child in dropped_bodies:
            continue
        parent_link = link_of[j["parent"]]
        shifts[child] = j["p_BM"]
        x_pf = (j["R_PF"], vsub(j["p_PF"], shifts[j["parent"]]))
        # R_MB = R_BM^T; identical Euler triples in F and M (the Rajagopal convention) give exactly R_PF R_MB = I.
        r_mb = transpose(j["R_BM"])
        # Elementary motions of X_FM: list of dict(name, type, axis, coordinate or mimic, limit).
        steps = []
        coord_range = osim.coordinates
        if j["type"] == "CustomJoint":
            const_translation = ZERO3
            for ax in j["axes"]:
                is_rot = ax["name"].startswith("rotation")
                if not ax["coords"]:
                    v = ax["func"](0.0)
                    if is_rot:
                        assert v == 0.0, "constant non-zero rotation not supported"
                    else:
                        const_translation = vadd(const_translation, vscale(v, ax["axis"]))
                    continue
                cname = ax["coords"][0]
                lo, hi = coord_range[cname]["range"]
                f = ax["func"]
                if isinstance(f, LinearFunction) and abs(f.slope) == 1.0 and f.intercept == 0.0 and \
                        cname not in [s.get("coord") for s in steps]:
                    # f(q) = +-q about a is q about +-a (the left side writes slope -1 or axis -1).
                    steps.append(dict(name=cname, type="revolute" if is_rot else "prismatic",
                                      axis=vscale(f.slope, ax["axis"]), coord=cname, limit=(lo, hi), rot=is_rot))
                elif isinstance(f, CubicSpline):
                    # Spline-coupled axis (walker_knee): a mimic of its coordinate, or dropped. The fit mode is
                    # knee_rot_fit for rotation axes and knee_translations for translation axes:
                    #   "origin" m*q with c = 0 (what is written), "affine" m*q + c, "exact" the spline itself
                    #   (study only: URDF cannot express it), "none"/False dropped.
                    mode = knee_rot_fit if is_rot else ("origin" if knee_translations is True else knee_translations)
                    if mode in ("none", False, None):
                        knee_info.setdefault(j["name"], {})[ax["name"]] = None
                        continue
                    flo, fhi = math.radians(fit_range_deg[0]), math.radians(fit_range_deg[1])
                    exact_fn = None
                    if mode == "origin":
                        m, c = fit_through_origin(f, flo, fhi, KNEE_FIT_SAMPLES), 0.0
                    elif mode == "affine":
                        m, c = fit_affine(f, flo, fhi, KNEE_FIT_SAMPLES)
                    elif mode == "exact":
                        m, c, exact_fn = 0.0, 0.0, f
                    else:
                        raise ValueError("unknown knee fit mode %r" % (mode,))
                    suffix = "_rot" + ax["name"][-1] if is_rot else "_trans" + ax["name"][-1]
                    a, b = m * lo + c, m * hi + c
                    mimic = (cname, m, c) if exact_fn is None else (cname, m, c, exact_fn)
                    steps.append(dict(name=cname + suffix, type="revolute" if is_rot else "prismatic",
                                      axis=ax["axis"], mimic=mimic, limit=(min(a, b), max(a, b)),
                                      rot=is_rot, coupling=(cname, f)))
                    knee_info.setdefault(j["name"], {})[ax["name"]] = (cname + suffix, m, c)
                else:
                    raise ValueError("unsupported transform axis function in " + j["name"])
            # URDF order must be OpenSim's: all translations (in F) first, then the rotations.
            steps = [s for s in steps if not s["rot"]] + [s for s in steps if s["rot"]]
            x_pf = (x_pf[0], vadd(x_pf[1], mat_vec(x_pf[0], const_translation)))
        elif j["type"] == "PinJoint":
            c = j["coords"][0]
            steps.append(dict(name=c, type="revolute", axis=(0.0, 0.0, 1.0), coord=c, limit=coord_range[c]["range"]))
        elif j["type"] == "UniversalJoint":
            for c, axis in zip(j["coords"], ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))):
                steps.append(dict(name=c, type="revolute", axis=axis, coord=c, limit=coord_range[c]["range"]))
        body = osim.bodies[child]
        inertial = (body["mass"], vsub(body["com"], shifts[child]), body["inertia"])
        if not steps:  # WeldJoint
            urdf.add_link(child, inertial)
            urdf.joints.append(UrdfJoint(j["name"], "fixed", parent_link, child, tf_mul(x_pf, (r_mb, ZERO3))))
            link_of[child] = child
            continue
        prev = parent_link
        for i, s in enumerate(steps):
            last = i == len(steps) - 1
            origin = x_pf if i == 0 else TF_IDENTITY
            axis = s["axis"]
            if last:
                if j["euler_PF"] == j["euler_BM"] and i == 0:
                    origin = (IDENTITY, origin[1])
                else:
                    origin = tf_mul(origin, (r_mb, ZERO3))
                axis = mat_vec(j["R_BM"], axis)
            link = child if last else s["name"] + "_link"
            urdf.add_link(link, inertial if last else None)
            urdf.joints.append(UrdfJoint(s["name"], s["type"], prev, link, origin, axis, s["limit"], s.get("mimic")))
            # The exact OpenSim function of the coordinate behind a mimic joint (written to the sidecar's
            # [couplings], which mmc applies; other URDF readers see the linear mimic).
            urdf.joints[-1].coupling = s.get("coupling")
            prev = link
        link_of[child] = child
    return urdf, shifts, knee_info


# ----------------------------------------------------------------------------------------------------------------
# Marker sets
# ----------------------------------------------------------------------------------------------------------------

def read_index_names(rel):
    """Names from a '# comment' + 'index<TAB>name' file, in index order."""
    out = []
    with open(project_path(rel)) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            idx, name = line.split("\t")
            assert int(idx) == len(out)
            out.append(name)
    return out


def read_pose2sim_tables(rel):
    tables, cur = {}, None
    with open(project_path(rel)) as f:
        for line in f:
            line = line.rstrip("\n")
            if not line or line.startswith("#"):
                continue
            if line.startswith("["):
                cur = line.strip("[]")
                tables[cur] = []
                continue
            idx, name = line.split("\t")
            tables[cur].append((None if idx == "None" else int(idx), name))
    return tables


def movi_seed_name(movi):
    """MOVI keypoint name -> seed marker name. Two published steps, composed:
    (1) PosePipeline's normalized_joint_name_dictionary['bml_movi_87'] (IntelligentSensingAndRehabilitation/
        PosePipeline, pose_pipeline/wrappers/bridging.py) renames, in MOVI order, lhee->'Left Heel',
        ltoe->'Left Big Toe', head->'Head', pelv->'Pelvis', thor->'Sternum', lank->'Left Ankle',
        lelb->'Left Elbow', lhip->'Left Hip', lhan->'Left Hand', lkne->'Left Knee', lsho->'Left Shoulder',
        lwri->'Left Wrist', lfoo->'Left Foot' (and the right side alike); the 63 other names are unchanged;
    (2) joint_renamer (MultiCameraTracking, multi_camera/analysis/biomechanics/opensim.py):
        'Sternum'->'Neck', 'Right '->'R', 'Left '->'L', 'Little'->'Small', 'Pelvis'->'CHip', drop spaces."""
    step1 = {"hee": "Heel", "toe": "Big Toe", "ank": "Ankle", "elb": "Elbow", "hip": "Hip", "han": "Hand",
             "kne": "Knee", "sho": "Shoulder", "wri": "Wrist", "foo": "Foot"}
    if movi == "head":
        human = "Head"
    elif movi == "pelv":
        human = "Pelvis"
    elif movi == "thor":
        human = "Sternum"
    elif len(movi) == 4 and movi[0] in "lr" and movi[1:] in step1:
        human = ("Left " if movi[0] == "l" else "Right ") + step1[movi[1:]]
    else:
        human = movi
    j = human.replace("Sternum", "Neck").replace("Right ", "R").replace("Left ", "L")
    j = j.replace("Little", "Small").replace("Pelvis", "CHip").replace(" ", "")
    return j


class Marker:
    def __init__(self, name, body, osim_offset, kind, weight=1.0, source=""):
        self.name, self.body, self.osim_offset, self.kind, self.weight, self.source = \
            name, body, osim_offset, kind, weight, source


def kind_from_fixed(fixed):
    """The seed's <fixed> flag is what nimblephysics/AddBiomechanics (the seed's fitter) reads to split
    markers into anatomical (fixed = true) and tracking (fixed = false) ones."""
    return "anatomical" if fixed else "tracking"


def build_movi_markers(seed, movi_names):
    markers, used = [], set()
    for name in movi_names:
        seed_name = movi_seed_name(name)
        if seed_name in seed.marker_by_name:
            m = seed.marker_by_name[seed_name]
            body, loc, note = m["body"], m["location"], "seed marker " + seed_name
            if body.startswith("calcn_"):
                # The seed fixes its toe keypoints (big toe, fourth toe, foot) to the calcaneus, ahead of the
                # metatarsophalangeal joint: a point there sinks under the floor as soon as the toes bend (the heel
                # rises over the ball in late stance). On a foot, those points move with the toes (SMPL, which the
                # MOVI markers come from, skins them to its toe joint): they move to the toes body, at the same place
                # at the all-zero pose.
                toes = "toes_" + body[-1]
                mtp = reexpress(seed, (0.0, 0.0, 0.0), toes, body)
                if loc[0] > mtp[0]:
                    loc, body = tuple(round(v, 10) for v in reexpress(seed, loc, body, toes)), toes
                    note += " (moved from %s to %s: ahead of the mtp joint)" % (m["body"], toes)
            markers.append(Marker(name, body, loc, kind_from_fixed(m["fixed"]), source=note))
            used.add(seed_name)
            continue
        side = name[0]
        if name[1:] == "wri":  # wrist centre: midpoint of the two radius wrist markers
            a = seed.marker_by_name[side + "writhumbside"]
            b = seed.marker_by_name[side + "wripinkieside"]
            assert a["body"] == b["body"]
            mid = vscale(0.5, vadd(a["location"], b["location"]))
            markers.append(Marker(name, a["body"], mid, "anatomical",
                                  source="added: midpoint of %swrithumbside and %swripinkieside" % (side, side)))
        elif name[1:] == "han":  # hand centre: the hand body's mass centre
            body = "hand_" + side
            markers.append(Marker(name, body, seed.bodies[body]["com"], "anatomical",
                                  source="added: mass centre of " + body))
        else:
            raise KeyError("no seed marker for MOVI keypoint %s (%s)" % (name, seed_name))
    unused = [m["name"] for m in seed.markers if m["name"] not in used]
    return markers, unused


def reexpress(osim, point, from_body, to_body):
    """A point fixed in from_body, expressed in to_body's OpenSim frame at the all-zero pose."""
    x = osim.body_transforms({})
    return tf_apply(tf_inv(x[to_body]), tf_apply(x[from_body], point))


def build_halpe_markers(seed, halpe, halpe_names):
    """Halpe-26 markers from Rajagopal2015_Halpe.osim, in halpe26 order. The Halpe model has no head body:
    its Nose and Head markers sit on the torso; here they move to the head body (same place at neutral neck).
    Eyes and ears are not in that model and get no marker."""
    out, missing = [], []
    for name in halpe_names:
        kp_name = "RKnee" if name == "Rknee" else name
        # The pipeline feeds Halpe names through joint_renamer too: the mid-hip is the model's CHip.
        osim_name = "CHip" if kp_name == "Hip" else kp_name
        if osim_name not in halpe.marker_by_name:
            missing.append(kp_name)
            continue
        m = halpe.marker_by_name[osim_name]
        body, loc, note = m["body"], m["location"], "Halpe marker " + osim_name
        if osim_name in ("Nose", "Head") and body == "torso":
            loc, body = reexpress(seed, loc, "torso", "head"), "head"
            note += " (moved from torso to head)"
        out.append(Marker(kp_name, body, loc, "anatomical", source=note))
    return out, missing


# ----------------------------------------------------------------------------------------------------------------
# Output helpers
# ----------------------------------------------------------------------------------------------------------------

def fnum(x):
    """Shortest round-trip decimal (Python repr, at most 17 significant digits); -0.0 printed as 0.0."""
    x = float(x)
    if x == 0.0:
        return "0.0"
    return repr(x)


def fvec(v):
    return " ".join(fnum(x) for x in v)


def write_text(rel, text):
    path = project_path(rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="\n") as f:
        f.write(text)
    os.replace(tmp, path)


def toml_str(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def toml_list(items):
    return "[" + ", ".join(toml_str(s) for s in items) + "]"


def urdf_text(urdf, header_comment):
    lines = ['<?xml version="1.0"?>', "<!-- " + header_comment + " -->", '<robot name="%s">' % MODEL_NAME]
    links = dict(urdf.links)
    link_written = set()

    def link_xml(name):
        inertial = links[name]
        if inertial is None:
            return ['  <link name="%s"/>' % name]
        mass, com, i6 = inertial
        return ['  <link name="%s">' % name,
                "    <inertial>",
                '      <origin xyz="%s" rpy="0.0 0.0 0.0"/>' % fvec(com),
                '      <mass value="%s"/>' % fnum(mass),
                '      <inertia ixx="%s" ixy="%s" ixz="%s" iyy="%s" iyz="%s" izz="%s"/>' % (
                    fnum(i6[0]), fnum(i6[3]), fnum(i6[4]), fnum(i6[1]), fnum(i6[5]), fnum(i6[2])),
                "    </inertial>",
                "  </link>"]

    lines += link_xml(urdf.links[0][0])
    link_written.add(urdf.links[0][0])
    for j in urdf.joints:
        if j.child not in link_written:
            lines += link_xml(j.child)
            link_written.add(j.child)
        rpy = matrix_to_rpy(j.origin[0])
        lines.append('  <joint name="%s" type="%s">' % (j.name, j.type))
        lines.append('    <parent link="%s"/>' % j.parent)
        lines.append('    <child link="%s"/>' % j.child)
        lines.append('    <origin xyz="%s" rpy="%s"/>' % (fvec(j.origin[1]), fvec(rpy)))
        if j.type != "fixed":
            lines.append('    <axis xyz="%s"/>' % fvec(j.axis))
            lines.append('    <limit lower="%s" upper="%s" effort="1000.0" velocity="100.0"/>' % (
                fnum(j.limit[0]), fnum(j.limit[1])))
            if j.mimic is not None:
                lines.append('    <mimic joint="%s" multiplier="%s" offset="%s"/>' % (
                    j.mimic[0], fnum(j.mimic[1]), fnum(j.mimic[2])))
        lines.append("  </joint>")
    assert link_written == set(links)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def parse_urdf_back(text):
    """Re-read the written URDF (well-formedness, and FK from the *printed* numbers)."""
    root = ET.fromstring(text)
    urdf = UrdfModel()
    for l in root.findall("link"):
        urdf.add_link(l.get("name"), None)
    for j in root.findall("joint"):
        o = j.find("origin")
        r, p, y = floats(o.get("rpy"))
        origin = (rpy_to_matrix(r, p, y), floats(o.get("xyz")))
        axis = floats(j.find("axis").get("xyz")) if j.find("axis") is not None else None
        mimic = None
        if j.find("mimic") is not None:
            mm = j.find("mimic")
            mimic = (mm.get("joint"), float(mm.get("multiplier")), float(mm.get("offset")))
        urdf.joints.append(UrdfJoint(j.get("name"), j.get("type"), j.find("parent").get("link"),
                                     j.find("child").get("link"), origin, axis, None, mimic))
    return urdf


# ----------------------------------------------------------------------------------------------------------------
# Checks and studies
# ----------------------------------------------------------------------------------------------------------------

def random_pose(rng, coord_names, ranges, zero_knees):
    q = {}
    for c in coord_names:
        lo, hi = ranges[c]
        q[c] = lo + (hi - lo) * rng.random()
    if zero_knees:
        q["knee_angle_r"] = q["knee_angle_l"] = 0.0
    return q


def exact_world_markers(seed, markers, q):
    x = seed.body_transforms(q)
    return [tf_apply(WORLD_FROM_OSIM_GROUND, tf_apply(x[m.body], m.osim_offset)) for m in markers]


def urdf_world_markers(urdf, shifts, markers, q):
    x = urdf.link_transforms(q)
    return [tf_apply(x[m.body], vsub(m.osim_offset, shifts[m.body])) for m in markers]


def max_diff(a, b):
    return max(vnorm(vsub(u, v)) for u, v in zip(a, b))


# URDF knee variants compared in the README (the first one is what the generator writes).
KNEE_VARIANTS = [
    ("chosen", "rotations 2, 3 and translations 1, 2 as mimic m*q (fit through 0 over 0-100 deg)",
     dict(knee_rot_fit="origin", knee_translations="origin")),
    ("no_trans", "as chosen, but the translations dropped",
     dict(knee_rot_fit="origin", knee_translations=False)),
    ("fit_0_70", "as chosen, but the slopes fitted over 0-70 deg",
     dict(knee_rot_fit="origin", knee_translations="origin", fit_range_deg=(0.0, 70.0))),
    ("affine", "rotations as mimic m*q + c (free intercept, 0-100 deg): not exact at q = 0",
     dict(knee_rot_fit="affine", knee_translations=False)),
    ("affine_trans", "affine rotations and translations (0-100 deg): not exact at q = 0",
     dict(knee_rot_fit="affine", knee_translations="affine")),
    ("hinge", "pure hinge about the flexion axis (splines dropped), for scale",
     dict(knee_rot_fit="none", knee_translations=False)),
    ("exact_rot", "spline rotations (not expressible in URDF), translations dropped: the effect of dropping "
     "the translations alone", dict(knee_rot_fit="exact", knee_translations=False)),
    ("exact_rot_lin_trans", "spline rotations, translations as mimic m*q: the effect of linear translations alone",
     dict(knee_rot_fit="exact", knee_translations="origin")),
    ("exact_all", "splines everywhere: must be 0 (checks the study itself)",
     dict(knee_rot_fit="exact", knee_translations="exact")),
]


def knee_study(seed, dropped, side, points, variants=KNEE_VARIANTS):
    """Femur-frame positions of points below the knee, exact OpenSim custom joint vs URDF variants, over knee
    angle ranges (0.1 deg steps; other coordinates 0). points: list of (label, body, osim_offset).
    Returns {variant: {range: {label: (max, rms)}}} in mm; label 'all' = worst point per sample."""
    ranges = {"0-70": 70.0, "0-120": 120.0}
    coord = "knee_angle_" + side
    femur = "femur_" + side
    hi_limit = seed.coordinates[coord]["range"][1]
    results = {}
    for vname, _, kw in variants:
        urdf, shifts, _ = build_urdf(seed, dropped, **kw)
        results[vname] = {}
        for rname, deg in ranges.items():
            n = int(round(deg * 10)) + 1  # 0.1 degree steps
            errs = {label: [] for label, _, _ in points}
            errs["all"] = []
            for i in range(n):
                qk = min(math.radians(deg) * i / (n - 1), hi_limit)
                q = {coord: qk}
                xe = seed.body_transforms(q, root=femur)  # femur_from_body (the femur frame is the same in both)
                xu = urdf.link_transforms(q, root=femur)
                worst = 0.0
                for label, body, off in points:
                    pe = tf_apply(xe[body], off)
                    pu = tf_apply(xu[body], vsub(off, shifts[body]))
                    e = vnorm(vsub(pe, pu)) * 1000.0
                    errs[label].append(e)
                    worst = max(worst, e)
                errs["all"].append(worst)
            results[vname][rname] = {k: (max(v), math.sqrt(sum(e * e for e in v) / len(v))) for k, v in errs.items()}
    return results


def limb_study(seed, markers, pairs, rng, n=2000):
    """Distance variation (max - min, mm) of keypoint pairs over random poses within all coordinate limits."""
    names = [m.name for m in markers]
    idx = {nm: i for i, nm in enumerate(names)}
    coords = seed.independent_coordinates()
    ranges = {c: seed.coordinates[c]["range"] for c in coords}
    ranges["pelvis_tx"] = ranges["pelvis_ty"] = ranges["pelvis_tz"] = (0.0, 0.0)
    dmin = {p: float("inf") for p in pairs}
    dmax = {p: 0.0 for p in pairs}
    for _ in range(n):
        q = random_pose(rng, coords, ranges, False)
        w = exact_world_markers(seed, markers, q)
        for a, b in pairs:
            d = vnorm(vsub(w[idx[a]], w[idx[b]]))
            dmin[(a, b)] = min(dmin[(a, b)], d)
            dmax[(a, b)] = max(dmax[(a, b)], d)
    q0 = exact_world_markers(seed, markers, {})
    return {p: ((dmax[p] - dmin[p]) * 1000.0, vnorm(vsub(q0[idx[p[0]]], q0[idx[p[1]]])) * 1000.0) for p in pairs}


def function_signature(f):
    """Comparable description of an OpenSim function (for model comparison)."""
    if isinstance(f, LinearFunction):
        return ("linear", f.slope, f.intercept)
    if isinstance(f, ConstantFunction):
        return ("constant", f.value)
    if isinstance(f, CubicSpline):
        return ("spline", tuple(f.x), tuple(f.y))
    if isinstance(f, MultiplierFunction):
        return ("multiplier", f.scale, function_signature(f.inner))
    raise ValueError(type(f))


def compare_models(a, b):
    """Kinematic and inertial differences between two OsimModels (markers not compared), as short strings."""
    out = []
    for name in a.bodies:
        if name not in b.bodies:
            out.append("body %s only in the first" % name)
        elif a.bodies[name] != b.bodies[name]:
            for k in ("mass", "com", "inertia"):
                if a.bodies[name][k] != b.bodies[name][k]:
                    out.append("body %s %s %s vs %s" % (name, k, a.bodies[name][k], b.bodies[name][k]))
    out += ["body %s only in the second" % n for n in b.bodies if n not in a.bodies]
    bj = {j["name"]: j for j in b.joints}
    for ja in a.joints:
        jb = bj.get(ja["name"])
        if jb is None:
            out.append("joint %s only in the first" % ja["name"])
            continue
        for k in ("type", "parent", "child", "p_PF", "euler_PF", "p_BM", "euler_BM", "coords"):
            if ja[k] != jb[k]:
                out.append("joint %s %s %s vs %s" % (ja["name"], k, ja[k], jb[k]))
        sig = lambda j: [(x["name"], x["coords"], x["axis"], function_signature(x["func"])) for x in j["axes"]]
        if sig(ja) != sig(jb):
            out.append("joint %s transform axes differ" % ja["name"])
    names_a = {j["name"] for j in a.joints}
    out += ["joint %s only in the second" % j["name"] for j in b.joints if j["name"] not in names_a]
    for c, ca in a.coordinates.items():
        cb = b.coordinates.get(c)
        if cb is None:
            continue
        for k in ("range", "default", "locked"):
            if ca[k] != cb[k]:
                out.append("coordinate %s %s %s vs %s" % (c, k, ca[k], cb[k]))
    return out


def validate_against_opensim(rel_dir=P2S_OSIM_DIR_REL):
    """Check OsimModel.body_transforms against OpenSim itself: Pose2Sim's demo ships a scaled LSTM model
    (Rajagopal-type legs with walker_knee: SimmSpline rotations, MultiplierFunction(SimmSpline) translations;
    CustomJoint spine and shoulders, Pin, Universal and Weld joints, coordinate couplers), an IK .mot and the body
    origins OpenSim computed from it (CSV, Z-up: x = Z_osim, y = X_osim, z = Y_osim). .mot rotations are in degrees,
    except the 'coupled' knee_angle_X_beta (left in radians by OpenSim): dependent coordinates are taken from the
    couplers instead. Returns (frames, bodies, {body: worst origin error in m}) or None if the files are absent."""
    paths = [project_path(os.path.join(rel_dir, f)) for f in (P2S_LSTM_OSIM, P2S_LSTM_MOT, P2S_LSTM_CSV)]
    if not all(os.path.exists(p) for p in paths):
        return None
    model = OsimModel(os.path.join(rel_dir, P2S_LSTM_OSIM))
    # OpenSim's motion type: a coordinate driving only translation axes is translational (metres in the .mot)
    used = [(ax["coords"][0], ax["name"][:3]) for j in model.joints for ax in j["axes"] if ax["coords"]]
    translational = {c for c, kind in used if kind == "tra"} - {c for c, kind in used if kind == "rot"}
    dependent = {d for d, _, _ in model.couplers}
    with open(paths[1]) as f:
        lines = f.read().split("\n")
    i = lines.index("endheader")
    header = [h.strip() for h in lines[i + 1].split("\t")]
    rows = [[float(v) for v in l.split()] for l in lines[i + 2:] if l.strip()]
    with open(paths[2]) as f:
        clines = f.read().split("\n")
    cheader = [c.strip() for c in clines[0].lstrip("# ").split(",")]
    crows = [[float(v) for v in l.split(",")] for l in clines[1:] if l.strip()]
    assert len(rows) == len(crows)
    worst = {}
    for r, c in zip(rows, crows):
        assert abs(r[0] - c[0]) < 1e-6
        q = {h: (v if h in translational else math.radians(v)) for h, v in zip(header[1:], r[1:])
             if h in model.coordinates and h not in dependent}
        x = model.body_transforms(q)
        for b in model.bodies:
            p = x[b][1]
            got = (c[cheader.index(b + "_x")], c[cheader.index(b + "_y")], c[cheader.index(b + "_z")])
            worst[b] = max(worst.get(b, 0.0), vnorm(vsub(got, (p[2], p[0], p[1]))))
    return len(rows), len(model.bodies), worst


def spline_end_condition_study(seed):
    """Largest difference between OpenSim's (FMM) spline and a natural spline on the walker_knee axes."""
    out = {}
    for j in seed.joints:
        if j["name"] != "walker_knee_r":
            continue
        for ax in j["axes"]:
            f = ax["func"]
            if isinstance(f, CubicSpline):
                nat = CubicSpline(f.x, f.y, "natural")
                lo, hi = f.x[0], f.x[-1]
                out[ax["name"]] = max(abs(f(lo + (hi - lo) * i / 2000) - nat(lo + (hi - lo) * i / 2000))
                                      for i in range(2001))
    return out


# ----------------------------------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------------------------------

# Keypoint sets derived from Halpe markers by name. Eyes and ears exist in the detector formats but not in
# Rajagopal2015_Halpe.osim (nor in Pose2Sim's models): they are keypoints without a model marker.
BODY25B_NAMES_1_4 = ["LEye", "REye", "LEar", "REar"]  # OpenPose BODY_25B indices 1-4 (COCO order)

# Limb pairs (skeleton-consistency loss on reconstructed keypoints): joint centre to joint centre along one
# bony segment, chosen anatomically (the keypoints' true positions are rigid-ish along these). The generator also
# measures how much each pair's distance varies *in this model* over random poses (README table): that shows how
# far the model's virtual-joint markers sit from the model's joint centres, not whether the pair is a bone.
MOVI_LIMBS = [
    ("lhip", "lkne"), ("lkne", "lank"), ("lank", "lfoo"), ("lsho", "lelb"), ("lelb", "lwri"), ("lwri", "lhan"),
    ("rhip", "rkne"), ("rkne", "rank"), ("rank", "rfoo"), ("rsho", "relb"), ("relb", "rwri"), ("rwri", "rhan"),
    ("lhip", "rhip"),
]
DETECTOR_LIMBS = [
    ("LShoulder", "LElbow"), ("LElbow", "LWrist"), ("RShoulder", "RElbow"), ("RElbow", "RWrist"),
    ("LHip", "LKnee"), ("LKnee", "LAnkle"), ("RHip", "RKnee"), ("RKnee", "RAnkle"), ("LHip", "RHip"),
    ("LAnkle", "LHeel"), ("LBigToe", "LSmallToe"), ("RAnkle", "RHeel"), ("RBigToe", "RSmallToe"),
]


def mirror_pairs(names, left, right):
    """(left, right) name pairs: a name starting with `left` whose `right` twin exists."""
    s = set(names)
    return [[n, right + n[len(left):]] for n in names
            if n.startswith(left) and right + n[len(left):] in s]


def main():
    seed = OsimModel(SEED_REL)
    halpe = OsimModel(HALPE_REL)
    raj2016 = OsimModel(RAJ2016_REL)
    movi_names = read_index_names(MOVI_NAMES_REL)
    halpe_names = read_index_names(HALPE_NAMES_REL)
    p2s = read_pose2sim_tables(P2S_IDS_REL)
    assert len(movi_names) == 87 and len(halpe_names) == 26
    diff_halpe = compare_models(seed, halpe)
    diff_raj = compare_models(seed, raj2016)
    print("seed vs Rajagopal2015_Halpe.osim:", "; ".join(diff_halpe))
    print("seed vs Rajagopal2016.osim:", "; ".join(diff_raj))
    # The Halpe markers are placed on the seed's bodies: that needs identical bodies and joint frames.
    assert all((d.startswith("coordinate") and " locked " in d) or "head" in d for d in diff_halpe), diff_halpe

    # --- bodies kept / dropped ---------------------------------------------------------------------------------
    all_marker_bodies = {m["body"] for m in seed.markers} | {m["body"] for m in halpe.markers}
    dropped = sorted(b for b in seed.bodies if b.startswith("patella"))
    assert not (set(dropped) & all_marker_bodies), "a dropped body carries markers"
    real_bodies = [j["child"] for j in seed.joints if j["child"] not in dropped]

    # --- coordinates ---------------------------------------------------------------------------------------------
    indep = seed.independent_coordinates()
    assert len(indep) == 40, indep
    locked = [c for c in indep if seed.coordinates[c]["locked"]]
    defaults = [(c, seed.coordinates[c]["default"]) for c in indep if abs(seed.coordinates[c]["default"]) > 1e-6]
    tiny_defaults = [(c, seed.coordinates[c]["default"]) for c in indep
                     if 0.0 < abs(seed.coordinates[c]["default"]) <= 1e-6]

    # --- the URDF ------------------------------------------------------------------------------------------------
    urdf, shifts, knee_info = build_urdf(seed, dropped)
    urdf_coords = [j.name for j in urdf.independent_joints()]
    assert sorted(urdf_coords) == sorted(indep), (sorted(urdf_coords), sorted(indep))
    moved = [(b, shifts[b]) for b in real_bodies if shifts[b] != ZERO3]

    # --- markers -------------------------------------------------------------------------------------------------
    movi_markers, seed_unused = build_movi_markers(seed, movi_names)
    halpe_markers, halpe_missing = build_halpe_markers(seed, halpe, halpe_names)
    halpe_by_name = {m.name: m for m in halpe_markers}

    def derived_set(names):
        out, missing = [], []
        for n in names:
            if n in halpe_by_name:
                h = halpe_by_name[n]
                out.append(Marker(n, h.body, h.osim_offset, h.kind, source=h.source))
            else:
                missing.append(n)
        return out, missing

    b25_table = dict((i, n) for i, n in p2s["BODY_25B"] if i is not None)
    for i, n in enumerate(BODY25B_NAMES_1_4):
        b25_table[i + 1] = n
    body25b_names = [b25_table[i] for i in range(25)]
    coco_table = dict((i, n) for i, n in p2s["COCO_17"] if i is not None)
    for i, n in enumerate(BODY25B_NAMES_1_4):
        coco_table[i + 1] = n
    coco17_names = [coco_table[i] for i in range(17)]
    halpe_kp_names = ["RKnee" if n == "Rknee" else n for n in halpe_names]
    body25b_markers, body25b_missing = derived_set(body25b_names)
    coco17_markers, coco17_missing = derived_set(coco17_names)
    for m in movi_markers + halpe_markers:
        assert m.body in real_bodies

    # --- check: URDF FK (in memory and re-read from the printed text) vs exact OpenSim FK ------------------------
    header = ("Generated by tools/models/generate_rajagopal_neck.py from %s; do not edit."
              % SEED_REL.replace(os.sep, "/"))
    urdf_xml = urdf_text(urdf, header)
    urdf_back = parse_urdf_back(urdf_xml)
    rng = random.Random(20240601)
    ranges = {c: seed.coordinates[c]["range"] for c in indep}
    check_sets = movi_markers + halpe_markers
    worst_zero, worst_zero_printed, flexed = 0.0, 0.0, []
    for k in range(200):
        zero = k < 100
        q = random_pose(rng, indep, ranges, zero)
        e = exact_world_markers(seed, check_sets, q)
        u = urdf_world_markers(urdf, shifts, check_sets, q)
        ub = urdf_world_markers(urdf_back, shifts, check_sets, q)
        if zero:
            worst_zero = max(worst_zero, max_diff(e, u))
            worst_zero_printed = max(worst_zero_printed, max_diff(e, ub))
        else:
            flexed.append((max(q["knee_angle_r"], q["knee_angle_l"]), max_diff(e, u)))
    print("check: URDF vs exact OpenSim FK, 100 random poses with knee_angle = 0, %d markers:" % len(check_sets))
    print("   max |difference| = %.3g m (in-memory URDF), %.3g m (URDF re-read from the written text)"
          % (worst_zero, worst_zero_printed))
    assert worst_zero < 1e-12 and worst_zero_printed < 1e-12, "URDF chain does not reproduce OpenSim at knee = 0"
    fl = sorted(flexed)
    print("check: 100 random poses with random knee flexion: max marker difference %.1f mm (median %.1f mm)"
          % (max(d for _, d in fl) * 1000, sorted(d for _, d in fl)[len(fl) // 2] * 1000))

    # --- the exact FK against OpenSim's own output ----------------------------------------------------------------
    validation = validate_against_opensim()
    if validation is not None:
        legs = max(e for b, e in validation[2].items() if not any(k in b for k in ("scap", "humer", "ulna", "radius",
                                                                                     "hand")))
        print("check: exact OpenSim FK vs OpenSim BodyKinematics (Pose2Sim LSTM model, %d frames, %d bodies): worst "
              "body origin %.2g m; pelvis, legs (walker_knee) and spine %.2g m" % (
                  validation[0], validation[1], max(validation[2].values()), legs))
        assert max(validation[2].values()) < 1e-5
        validation = (validation[0], validation[1], max(validation[2].values()), legs)

    # --- the knee approximation study ------------------------------------------------------------------------------
    def below_knee_points(side):
        pts = [("ankle centre", "talus_" + side, ZERO3)]
        mk = {m.name: m for m in movi_markers}
        pts.append(("heel (%shee)" % side, mk[side + "hee"].body, mk[side + "hee"].osim_offset))
        pts.append(("toe (%stoe)" % side, mk[side + "toe"].body, mk[side + "toe"].osim_offset))
        for m in movi_markers:
            if m.body.endswith("_" + side) and m.body.split("_")[0] in ("tibia", "talus", "calcn", "toes") and \
                    m.name not in (side + "hee", side + "toe"):
                pts.append((m.name, m.body, m.osim_offset))
        return pts

    study = {"r": knee_study(seed, dropped, "r", below_knee_points("r")),
             "l": knee_study(seed, dropped, "l", below_knee_points("l"), KNEE_VARIANTS[:1])}
    print("knee approximation (right knee; femur-frame position error, mm, max / RMS):")
    for v, by_range in study["r"].items():
        line = "   %-17s" % v
        for r, vals in by_range.items():
            line += "  %s deg: ankle %.2f/%.2f heel %.2f/%.2f toe %.2f/%.2f all %.2f" % (
                r, *vals["ankle centre"], *vals["heel (rhee)"], *vals["toe (rtoe)"], vals["all"][0])
        print(line)
    assert study["r"]["exact_all"]["0-120"]["all"][0] < 1e-9, "knee study machinery broken"
    lr_diff = max(abs(study["r"][v][r]["all"][0] - study["l"][v][r]["all"][0]) for v in study["l"] for r in
                  study["l"][v])
    print("   left knee (chosen variant): same figures within %.2g mm" % lr_diff)
    spline_nat = spline_end_condition_study(seed)
    print("spline end conditions: |FMM (OpenSim) - natural| max on walker_knee_r axes:",
          ", ".join("%s %.3g" % (k, v) for k, v in spline_nat.items()))

    # --- limbs -----------------------------------------------------------------------------------------------------
    limb_rng = random.Random(7)
    movi_limb_var = limb_study(seed, movi_markers, MOVI_LIMBS, limb_rng)
    det_limb_var = limb_study(seed, halpe_markers, DETECTOR_LIMBS, limb_rng)
    movi_limbs = [list(p) for p in MOVI_LIMBS]
    det_limbs = [list(p) for p in DETECTOR_LIMBS]
    print("limbs: model length at the zero pose / its variation over 2000 random poses within limits (mm):")
    for p, (var, l0) in list(movi_limb_var.items()) + list(det_limb_var.items()):
        print("   %-22s %7.1f %7.1f" % ("-".join(p), l0, var))

    # --- write the URDF ------------------------------------------------------------------------------------------
    write_text(os.path.join(MODEL_DIR_REL, MODEL_NAME + ".urdf"), urdf_xml)

    # --- model sidecar -------------------------------------------------------------------------------------------
    groups = []
    paired = {"ulna": "forearm", "radius": "forearm"}  # the seed's fitter groups ulna with radius
    for b in real_bodies:
        base, _, side = b.rpartition("_")
        if base in paired:
            g = paired[base] + "_" + side
        else:
            g = b
        for gi in groups:
            if gi[0] == g:
                gi[1].append(b)
                break
        else:
            groups.append((g, [b]))
    sidecar = ["# Generated by tools/models/generate_rajagopal_neck.py; do not edit.",
               "[model]",
               'name = "%s"' % MODEL_NAME,
               'urdf = "%s.urdf"' % MODEL_NAME,
               "source = %s" % toml_str(
                   "OpenSim Rajagopal2016 without muscles + 3-DOF neck, as used by Cotton et al. 2023 "
                   "(MultiCameraTracking NimbleModels/Rajagopal_Neck_mbl_movi_87_rev15.osim); knee splines "
                   "as linear mimic joints in the URDF and exact in [couplings], patellae dropped"),
               "",
               "[coordinates]",
               "locked = " + toml_list(locked),
               "",
               "[coordinates.default]"]
    sidecar += ["%s = %s" % (c, fnum(v)) for c, v in defaults]
    sidecar += ["", "[scale_groups]"]
    sidecar += ["%s = %s" % (g, toml_list(bs)) for g, bs in groups]
    # Exact couplings: the URDF's <mimic> joints at the knees are linear fits; these are OpenSim's own SimmSplines
    # (y already multiplied by any MultiplierFunction scale), in the URDF joint's axis convention.
    for j in urdf.joints:
        coupling = getattr(j, "coupling", None)
        if coupling is None:
            continue
        coordinate, fn = coupling
        scale = 1.0
        if isinstance(fn, MultiplierFunction):
            fn, scale = fn.inner, fn.scale
        assert isinstance(fn, CubicSpline) and fn.end == "fmm"
        sidecar += ["", "[couplings.%s]" % j.name,
                    'coordinate = "%s"' % coordinate,
                    'function = "simm_spline"',
                    "x = [%s]" % ", ".join(fnum(v) for v in fn.x),
                    "y = [%s]" % ", ".join(fnum(scale * v) for v in fn.y)]
    write_text(os.path.join(MODEL_DIR_REL, MODEL_NAME + ".toml"), "\n".join(sidecar) + "\n")
    grouped = [b for _, bs in groups for b in bs]
    assert sorted(grouped) == sorted(real_bodies) and len(grouped) == len(set(grouped))

    # --- marker sets ---------------------------------------------------------------------------------------------
    def marker_set_text(set_name, markers, note):
        lines = ["# Generated by tools/models/generate_rajagopal_neck.py; do not edit.", "# " + note,
                 "[marker_set]", 'name = "%s"' % set_name, 'model = "%s"' % MODEL_NAME]
        for m in markers:
            lines += ["", "[[marker]]", "name = %s" % toml_str(m.name), 'body = "%s"' % m.body,
                      "offset = [%s]" % ", ".join(fnum(x) for x in vsub(m.osim_offset, shifts[m.body])),
                      'kind = "%s"' % m.kind, "weight = %s" % fnum(m.weight)]
        return "\n".join(lines) + "\n"

    write_text(os.path.join(MODEL_DIR_REL, "markers_movi87.toml"), marker_set_text(
        "MOVI_87", movi_markers, "87 MOVI keypoints: 83 seed markers (renamed) + lwri, rwri, lhan, rhan added."))
    write_text(os.path.join(MODEL_DIR_REL, "markers_halpe26.toml"), marker_set_text(
        "HALPE_26", halpe_markers, "Halpe-26 markers of Rajagopal2015_Halpe.osim; no marker for: "
        + ", ".join(halpe_missing) + "."))
    write_text(os.path.join(MODEL_DIR_REL, "markers_body25b.toml"), marker_set_text(
        "BODY_25B", body25b_markers, "From the Halpe markers by name; no marker for: "
        + ", ".join(body25b_missing) + "."))
    write_text(os.path.join(MODEL_DIR_REL, "markers_coco17.toml"), marker_set_text(
        "COCO_17", coco17_markers, "From the Halpe markers by name; no marker for: "
        + ", ".join(coco17_missing) + "."))

    # --- keypoint sets -------------------------------------------------------------------------------------------
    def keypoint_set_text(set_name, names, limbs, lr, note):
        lines = ["# Generated by tools/models/generate_rajagopal_neck.py; do not edit.", "# " + note,
                 "[keypoint_set]", 'name = "%s"' % set_name,
                 "keypoints = " + toml_list(names),
                 "limbs = [" + ", ".join(toml_list(p) for p in limbs) + "]",
                 "left_right = [" + ", ".join(toml_list(p) for p in lr) + "]"]
        return "\n".join(lines) + "\n"

    def limbs_in(names):
        s = set(names)
        return [p for p in det_limbs if p[0] in s and p[1] in s]

    write_text(os.path.join(KEYPOINT_DIR_REL, "movi87.toml"), keypoint_set_text(
        "MOVI_87", movi_names, movi_limbs, mirror_pairs(movi_names, "l", "r"),
        "BML-MoVi 87 in MeTRAbs order (isarandi/PosePile)."))
    write_text(os.path.join(KEYPOINT_DIR_REL, "halpe26.toml"), keypoint_set_text(
        "HALPE_26", halpe_kp_names, limbs_in(halpe_kp_names), mirror_pairs(halpe_kp_names, "L", "R"),
        "Halpe-FullBody body keypoints 0-25 (index 14 spelled RKnee as in Pose2Sim)."))
    write_text(os.path.join(KEYPOINT_DIR_REL, "body25b.toml"), keypoint_set_text(
        "BODY_25B", body25b_names, limbs_in(body25b_names), mirror_pairs(body25b_names, "L", "R"),
        "OpenPose BODY_25B, names as Pose2Sim (17 Neck = upper neck, 18 Head = head top)."))
    write_text(os.path.join(KEYPOINT_DIR_REL, "coco17.toml"), keypoint_set_text(
        "COCO_17", coco17_names, limbs_in(coco17_names), mirror_pairs(coco17_names, "L", "R"),
        "COCO-17, names as Pose2Sim."))

    # --- FK reference for the C++ tests --------------------------------------------------------------------------
    ref_rng = random.Random(42)
    ref = ["# rajagopal_neck forward-kinematics reference, generated by tools/models/generate_rajagopal_neck.py.",
           "# 'exact' = world (Z-up) positions in metres of the MOVI_87 markers by the exact OpenSim semantics of",
           "# " + SEED_REL.replace(os.sep, "/") + " (walker_knee with its SimmSplines, OpenSim's FMM",
           "# end conditions), world_from_osim_ground = Rx(+90 deg), markers as in markers_movi87.toml (the same",
           "# physical points; offsets there are in the URDF link frames). Coordinates in radians / metres, all",
           "# uniform random within their limits (locked ones too); the first 4 poses have both knees at 0, where",
           "# the URDF reproduces these values to < 1e-12 m; with knee flexion the URDF differs (mimic approximation).",
           "coordinates " + " ".join(urdf_coords),
           "markers " + " ".join(m.name for m in movi_markers)]
    ref_knees = []
    for k in range(8):
        q = random_pose(ref_rng, urdf_coords, ranges, k < 4)
        e = exact_world_markers(seed, movi_markers, q)
        ref.append("pose " + " ".join(fnum(q[c]) for c in urdf_coords))
        ref.append("exact " + " ".join(fnum(x) for p in e for x in p))
        u = urdf_world_markers(urdf, shifts, movi_markers, q)
        ref_knees.append((math.degrees(q["knee_angle_r"]), math.degrees(q["knee_angle_l"]), max_diff(e, u)))
        print("reference pose %d: knees %.1f / %.1f deg, URDF - exact max %.3g m" % (
            k, math.degrees(q["knee_angle_r"]), math.degrees(q["knee_angle_l"]), max_diff(e, u)))
    write_text(REFERENCE_REL, "\n".join(ref) + "\n")

    # --- README --------------------------------------------------------------------------------------------------
    ctx = dict(seed=seed, halpe=halpe, raj2016=raj2016, urdf=urdf, shifts=shifts, moved=moved, dropped=dropped,
               knee_info=knee_info, study=study, spline_nat=spline_nat, worst_zero=worst_zero,
               worst_zero_printed=worst_zero_printed, flexed=fl, movi_markers=movi_markers, seed_unused=seed_unused,
               halpe_markers=halpe_markers, halpe_missing=halpe_missing, body25b_missing=body25b_missing,
               coco17_missing=coco17_missing, movi_limb_var=movi_limb_var, det_limb_var=det_limb_var,
               locked=locked, defaults=defaults, tiny_defaults=tiny_defaults, groups=groups, urdf_coords=urdf_coords,
               real_bodies=real_bodies, body25b_names=body25b_names, coco17_names=coco17_names,
               ref_knees=ref_knees, diff_halpe=diff_halpe, diff_raj=diff_raj, validation=validation)
    readme = make_readme(ctx)
    write_text(os.path.join(MODEL_DIR_REL, "README.md"), readme)
    print("wrote %s, %s, 4 marker sets, 4 keypoint sets, README.md, %s" % (
        os.path.join(MODEL_DIR_REL, MODEL_NAME + ".urdf"), os.path.join(MODEL_DIR_REL, MODEL_NAME + ".toml"),
        REFERENCE_REL))


def fit_residual(fn, m, c, deg_hi):
    """max |spline(q) - (m q + c)| for q in [0, deg_hi] (0.1 deg steps), in the spline's units."""
    n = int(round(deg_hi * 10)) + 1
    return max(abs(fn(math.radians(deg_hi) * i / (n - 1)) - (m * math.radians(deg_hi) * i / (n - 1) + c))
               for i in range(n))


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def make_readme(ctx):
    """The model's README: what it is, where each number comes from, and every approximation with its
    measured effect. All figures are computed by this script, so the README always matches the files."""
    seed, halpe, raj = ctx["seed"], ctx["halpe"], ctx["raj2016"]
    urdf, shifts = ctx["urdf"], ctx["shifts"]
    study = ctx["study"]
    n_links = len(urdf.links)
    n_massless = sum(1 for _, i in urdf.links if i is None)
    n_mimic = sum(1 for j in urdf.joints if j.mimic is not None)
    seed_rel = SEED_REL.replace(os.sep, "/")
    halpe_rel = HALPE_REL.replace(os.sep, "/")
    raj_rel = RAJ2016_REL.replace(os.sep, "/")
    L = []
    w = L.append

    w("# rajagopal_neck: full-body model for mmc")
    w("")
    w("Generated by `tools/models/generate_rajagopal_neck.py` (run it from the project root; it rewrites every file "
      "below byte for byte and prints its checks). Do not edit the generated files by hand.")
    w("")
    w("## What it is")
    w("")
    w("The kinematic skeleton of the model the published pipeline fitted (Cotton et al. 2023, "
      "IntelligentSensingAndRehabilitation/MultiCameraTracking, `NimbleModels/Rajagopal_Neck_mbl_movi_87_rev15.osim`): "
      "the Rajagopal et al. 2016 full-body model without muscles, plus a separate `head` body on a 3-DOF neck "
      "(`head_torso`: neck_flexion, neck_bending, neck_rotation), and the 85 MOVI-named markers of that file. "
      "It has %d bodies and %d coordinates, %d of them independent (`knee_angle_{r,l}_beta` drive the patellae "
      "through coordinate couplers)." % (len(seed.bodies), len(seed.coordinates), len(seed.independent_coordinates())))
    w("")
    w("As URDF (`rajagopal_neck.urdf`): %d links (%d real bodies with OpenSim's inertia, %d massless chain links, "
      "`ground`, `ground_opensim`), %d joints: 1 fixed (`ground_yup`), %d independent ones named after the OpenSim "
      "coordinates (%d revolute, 3 prismatic) and %d mimic joints for the knee. No visuals, no collisions."
      % (n_links, len(ctx["real_bodies"]), n_massless - 2, len(urdf.joints), len(ctx["urdf_coords"]),
         len(ctx["urdf_coords"]) - 3, n_mimic))
    w("")
    w("| file | content |")
    w("|---|---|")
    w("| `rajagopal_neck.urdf` | the tree; inertial data from the seed .osim |")
    w("| `rajagopal_neck.toml` | sidecar: locked coordinates, non-zero defaults, scale groups |")
    w("| `markers_movi87.toml` | MOVI_87 (87 markers, bml_movi_87 order) |")
    w("| `markers_halpe26.toml` | HALPE_26 (%d of 26 keypoints have a marker) |" % len(ctx["halpe_markers"]))
    w("| `markers_body25b.toml` | BODY_25B (%d of 25) |" % (25 - len(ctx["body25b_missing"])))
    w("| `markers_coco17.toml` | COCO_17 (%d of 17) |" % (17 - len(ctx["coco17_missing"])))
    w("| `../keypoints/{movi87,halpe26,body25b,coco17}.toml` | keypoint orders, limb pairs, left/right pairs |")
    w("| `../../tests/data/rajagopal_neck_fk_reference.txt` | world marker positions by the exact OpenSim semantics |")
    w("")
    w("## Where the numbers come from")
    w("")
    w("- Segment frames, joint offsets (`p_PF`, `R_PF`, `p_BM`, `R_BM`), joint axes, coordinate ranges, locks, "
      "defaults, masses, mass centres, inertias, MOVI marker locations and `<fixed>` flags: `%s` "
      "(MultiCameraTracking b88115e; repository GPL-3, used as a source of facts only; no code taken)." % seed_rel)
    w("- Halpe-26 marker locations: `%s`. Same bodies, inertias, joint frames, axes and ranges as the seed "
      "(compared by the script); its only differences: %s." % (halpe_rel, "; ".join(ctx["diff_halpe"])))
    w("- Keypoint orders: `keypoint-names/bml_movi_87.txt`, `halpe26.txt`, `pose2sim_skeletons_ids.txt` "
      "(BODY_25B and COCO_17 indices 1-4 are the eyes and ears, LEye REye LEar REar, as in OpenPose/COCO; "
      "Pose2Sim's tables leave them out).")
    w("- MOVI name -> seed marker name: PosePipeline's `normalized_joint_name_dictionary['bml_movi_87']` "
      "(pose_pipeline/wrappers/bridging.py: lhee -> 'Left Heel', ltoe -> 'Left Big Toe', head -> 'Head', "
      "pelv -> 'Pelvis', thor -> 'Sternum', lank/lelb/lhip/lhan/lkne/lsho/lwri/lfoo -> 'Left Ankle'/'Left Elbow'/"
      "'Left Hip'/'Left Hand'/'Left Knee'/'Left Shoulder'/'Left Wrist'/'Left Foot', right alike) followed by "
      "MultiCameraTracking's `joint_renamer` (multi_camera/analysis/biomechanics/opensim.py: 'Sternum' -> 'Neck', "
      "'Right ' -> 'R', 'Left ' -> 'L', 'Little' -> 'Small', 'Pelvis' -> 'CHip', spaces removed). So "
      "rhee = RHeel, rtoe = RBigToe, pelv = CHip, thor = Neck (the seed's `sternum` is the MOVI surface marker "
      "`sternum`), rsho = RShoulder (on the torso), rfoo = RFoot, and so on.")
    w("- Toe keypoints on the toes: the seed fixes ltoe/rtoe (big toe), lfourthtoe/rfourthtoe and lfoo/rfoo to the "
      "calcaneus, 2.4-4.7 cm ahead of the metatarsophalangeal joint, where they sink up to 1 cm under the floor as "
      "soon as the toes bend in late stance. A real foot's toe points move with the toes (SMPL, which the MOVI "
      "markers come from, skins them to its toe joint), so `markers_movi87.toml` attaches these six to `toes_l` / "
      "`toes_r`, at the same place at the all-zero pose. They differ from the seed's only when mtp_angle is not 0; "
      "with them, the mtp coordinate is observed by the MOVI set.")
    w("- The marker kind: nimblephysics' OpenSim parser (the seed's fitter, AddBiomechanics' engine) puts markers "
      "with `<fixed>true</fixed>` in its anatomical list and the others in its tracking list; the same rule here.")
    w("- `%s` is only compared (seed listed first): %s. Everything else kinematic and inertial is equal."
      % (raj_rel, "; ".join(ctx["diff_raj"])))
    w("")
    w("## Conventions")
    w("")
    w("- `ground` is the mmc world (Z-up). `ground_yup` (fixed, rpy = (pi/2, 0, 0), i.e. Rx(+90 deg)) leads to "
      "`ground_opensim`, OpenSim's Y-up ground: Y_osim -> Z_world, Z_osim -> -Y_world, X unchanged.")
    w("- URDF semantics: child_link = parent_link * Origin(xyz, rpy) * Motion(axis, q), rpy = Rz(yaw) Ry(pitch) "
      "Rx(roll). Numbers are printed as Python `repr` (shortest decimal that round-trips, <= 17 digits).")
    w("- OpenSim semantics (the script's reference FK): X_parent_child = X_PF * X_FM(q) * inv(X_BM); offset "
      "orientations are body-fixed X-Y-Z Euler angles; CustomJoint X_FM: rotation Rot(a1,f1) Rot(a2,f2) Rot(a3,f3), "
      "translation sum f_i a_i in F; PinJoint Rot(Z, q); UniversalJoint Rot(X, q1) Rot(Y, q2).")
    w("- A multi-axis joint is a chain of URDF joints, one per transform axis, in OpenSim's order (translations, "
      "then rotation1, 2, 3), through massless links `<joint>_link` (no `<inertial>`). The first joint of a chain "
      "carries X_PF in its origin; the last carries R_MB (= R_BM^T) in its origin and its axis is R_BM * a "
      "(Motion(a, q) [R_MB, 0] = [R_MB, 0] Motion(R_BM a, q)). A left-side `LinearFunction` slope of -1 "
      "becomes a negated axis. Translation axes with constant 0 and rotation axes with constant 0 add nothing.")
    w("- Joint limits = OpenSim coordinate ranges; effort 1000 and velocity 100 are placeholders (no dynamics here).")
    w("- The independent joints in URDF document order (also the order of the FK reference file): "
      + ", ".join("`%s`" % c for c in ctx["urdf_coords"]) + ".")
    w("")
    w("## Body frames: which origins moved")
    w("")
    w("Every real body keeps OpenSim's body-frame orientation exactly. Its URDF origin is OpenSim's origin, except "
      "where the joint's child offset has a non-zero translation p_BM: there the link origin is the joint centre "
      "(the M origin), axes unchanged. Reason: mmc scales a body component-wise in its own axes about its own "
      "origin; OpenSim scales p_BM and the markers with the child's factors, so child geometry relative to the "
      "joint centre scales alike either way. Every marker and the mass centre on a moved body are re-expressed as "
      "offset - p_BM, and a child joint's parent offset on it as p_PF - p_BM.")
    w("")
    rows = [("`%s`" % b, "`%s`" % j["name"], ", ".join("%.7f" % v for v in p), "%.3f" % (vnorm(p) * 1000.0))
            for b, p in ctx["moved"] for j in [seed.joint_of_child[b]]]
    w(md_table(["body", "joint", "p_BM (m, body axes): link origin = OpenSim origin + p_BM", "|p_BM| (mm)"], rows))
    w("")
    w("All other bodies: p_BM = 0, origin unchanged. Note the neck's parent offset in the torso (%s) and p_BM in the "
      "head (%s) differ by %.3g m: at neutral neck the head's OpenSim origin is that far above the torso's."
      % (fnum(seed.joint_of_child["head"]["p_PF"][1]), fnum(seed.joint_of_child["head"]["p_BM"][1]),
         seed.joint_of_child["head"]["p_PF"][1] - seed.joint_of_child["head"]["p_BM"][1]))
    w("")
    w("## What is approximated, with measured effect sizes")
    w("")
    w("### 1. The knee (walker_knee_r / walker_knee_l)")
    w("")
    w("OpenSim: rotation1 about X = knee_angle (linear 1, 0; left side axis -X); rotation2 about Z and rotation3 "
      "about Y are SimmSplines of knee_angle (rotation3 reaches %.3f rad = %.1f deg at 90 deg); translation1 (along Y) "
      "and translation2 (along Z) are SimmSplines up to %.1f mm and %.1f mm; translation3 = 0."
      % (seed.joints[2]["axes"][2]["func"](math.pi / 2), math.degrees(seed.joints[2]["axes"][2]["func"](math.pi / 2)),
         max(abs(v) for v in seed.joints[2]["axes"][3]["func"].y) * 1000,
         max(abs(v) for v in seed.joints[2]["axes"][4]["func"].y) * 1000))
    w("")
    kr = ctx["knee_info"]["walker_knee_r"]
    w("URDF, in OpenSim's order (translations in F first, then the rotations): `%s` (prismatic along Y of F) and "
      "`%s` (along Z of F), `knee_angle_X` (revolute about X of F, the independent one), `%s` (about Z) and `%s` "
      "(about R_BM * Y); all but `knee_angle_X` are `<mimic joint=\"knee_angle_X\" multiplier=\"m\" "
      "offset=\"0\"/>` (X = r, l). m is the least-squares slope of the spline through the origin over knee %g-%g deg "
      "(%d uniform samples). The offset is fixed at 0 because the splines are 0 at 0: the standing pose, where "
      "markers are placed and scaled, stays exact (checked to 1e-12 m below); a free intercept is better on average "
      "but wrong at full extension (variants `affine` below)."
      % (kr["translation1"][0].replace("_r_", "_X_"), kr["translation2"][0].replace("_r_", "_X_"),
         kr["rotation2"][0].replace("_r_", "_X_"), kr["rotation3"][0].replace("_r_", "_X_"),
         KNEE_FIT_RANGE_DEG[0], KNEE_FIT_RANGE_DEG[1], KNEE_FIT_SAMPLES))
    w("")
    rows = []
    for jn in ("walker_knee_r", "walker_knee_l"):
        j = [x for x in seed.joints if x["name"] == jn][0]
        for ax in j["axes"]:
            info = ctx["knee_info"][jn].get(ax["name"])
            if not info:
                continue
            name, m, c = info
            is_rot = ax["name"].startswith("rotation")
            k = 180.0 / math.pi if is_rot else 1000.0
            ma, ca = fit_affine(ax["func"], 0.0, math.radians(KNEE_FIT_RANGE_DEG[1]), KNEE_FIT_SAMPLES)
            rows.append(("`%s`" % name, ax["name"], fnum(m) + (" rad/rad" if is_rot else " m/rad"),
                         "%.3f / %.3f %s" % (fit_residual(ax["func"], m, c, 70.0) * k,
                                             fit_residual(ax["func"], m, c, 120.0) * k, "deg" if is_rot else "mm"),
                         "%.6f, %.6f" % (ma, ca)))
    w(md_table(["mimic joint", "OpenSim axis", "multiplier m (offset 0)", "max fit error 0-70 / 0-120 deg",
                "free-intercept fit (m, c), for comparison"], rows))
    w("")
    sr = study["r"]
    knee_r = [x for x in seed.joints if x["name"] == "walker_knee_r"][0]
    rot3_err_70 = fit_residual(knee_r["axes"][2]["func"], kr["rotation3"][1], kr["rotation3"][2], 70.0) * 180 / math.pi
    w("Why the translations are kept (as linear mimics) rather than dropped: with exact spline rotations, dropping "
      "the translations alone (`exact_rot`) moves the ankle by up to %.1f mm (RMS %.1f) over 0-70 deg and %.1f mm "
      "over 0-120 deg; linear mimics cut that to %.1f / %.1f mm (`exact_rot_lin_trans`). Within the whole "
      "approximation they improve the ankle RMS from %.1f to %.1f mm and the heel RMS from %.1f to %.1f mm over "
      "0-70 deg (`no_trans` vs `chosen`); the toes are dominated by the rotation3 fit either way. Set "
      "`KNEE_MIMIC_TRANSLATIONS = False` in the script to drop them."
      % (sr["exact_rot"]["0-70"]["ankle centre"][0], sr["exact_rot"]["0-70"]["ankle centre"][1],
         sr["exact_rot"]["0-120"]["ankle centre"][0], sr["exact_rot_lin_trans"]["0-70"]["ankle centre"][0],
         sr["exact_rot_lin_trans"]["0-120"]["ankle centre"][0], sr["no_trans"]["0-70"]["ankle centre"][1],
         sr["chosen"]["0-70"]["ankle centre"][1], sr["no_trans"]["0-70"]["heel (rhee)"][1],
         sr["chosen"]["0-70"]["heel (rhee)"][1]))
    w("")
    w("Effect: position error relative to the femur frame, exact OpenSim custom joint vs URDF, knee angle swept in "
      "0.1 deg steps, all other coordinates 0; ankle = ankle joint centre (talus origin), heel = `rhee` (RHeel), "
      "toe = `rtoe` (RBigToe), all = worst of ankle, heel, toe and every other MOVI marker on tibia, talus, calcn, "
      "toes. Right knee; the left knee (chosen variant) gives the same figures within %.1g mm." %
      max(abs(study["r"]["chosen"][r]["all"][0] - study["l"]["chosen"][r]["all"][0]) for r in ("0-70", "0-120")))
    w("")
    rows = []
    for vname, desc, _ in KNEE_VARIANTS:
        for r, label in (("0-70", "0-70 (walking)"), ("0-120", "0-120 (full range)")):
            v = study["r"][vname][r]
            rows.append(("**%s**" % vname if vname == "chosen" else vname, label,
                         "%.1f / %.1f" % v["ankle centre"], "%.1f / %.1f" % v["heel (rhee)"],
                         "%.1f / %.1f" % v["toe (rtoe)"], "%.1f / %.1f" % v["all"]))
    w(md_table(["variant", "knee range (deg)", "ankle max / RMS (mm)", "heel max / RMS (mm)", "toe max / RMS (mm)",
                "all max / RMS (mm)"], rows))
    w("")
    for vname, desc, _ in KNEE_VARIANTS:
        w("- `%s`: %s" % (vname, desc))
    w("")
    w("Whole-body check printed by the script: at 100 random poses with both knees at 0 all %d markers "
      "(MOVI + Halpe) agree between the URDF and the exact OpenSim FK to %.2g m (%.2g m after re-reading the written "
      "URDF text); at 100 random poses with random knee flexion the worst marker differs by %.1f mm (median of the "
      "per-pose worst %.1f mm). Conclusion: the URDF knee is exact standing and good to a few mm at the ankle in "
      "gait, but the foot's orientation (tibial rotation) is off by up to %.1f deg over 0-70 deg. That is what DART, "
      "KDL, Pinocchio or any other URDF reader sees. **mmc itself does not use the linear fits**: the sidecar's "
      "`[couplings]` carry OpenSim's own SimmSplines for the eight mimic joints and `mmc::io::loadModel` applies them, "
      "so mmc reproduces the exact walker_knee; its test reproduces all 8 reference poses (knees bent included) to "
      "1e-12 m. Only `mmc::io::loadUrdf` alone (no sidecar) gives the linear approximation."
      % (len(ctx["movi_markers"]) + len(ctx["halpe_markers"]), ctx["worst_zero"], ctx["worst_zero_printed"],
         max(d for _, d in ctx["flexed"]) * 1000, sorted(d for _, d in ctx["flexed"])[len(ctx["flexed"]) // 2] * 1000,
         rot3_err_70))
    w("")
    if ctx["validation"] is not None:
        v = ctx["validation"]
        w("The exact OpenSim FK of the script was itself checked against OpenSim: Pose2Sim's demo ships a scaled "
          "model with the same walker_knee (SimmSpline rotations, MultiplierFunction(SimmSpline) translations), "
          "CustomJoint spine and shoulders, Pin, Universal and Weld joints and couplers, an IK `.mot` and the body "
          "origins OpenSim computed from it (`%s/%s`). Over its %d frames the script reproduces all %d body origins "
          "to %.2g m (pelvis, legs and spine to %.2g m; the .mot's 8-decimal values limit this)."
          % (P2S_OSIM_DIR_REL.replace(os.sep, "/"), P2S_LSTM_CSV, v[0], v[1], v[2], v[3]))
        w("")
    w("### 2. SimmSpline end conditions (affects the exact reference, not the URDF)")
    w("")
    w("OpenSim's SimmSpline is not a natural spline: it uses the Forsythe-Malcolm-Moler end conditions (third "
      "derivative at each end = that of the cubic through the four end knots) and extrapolates linearly. The "
      "script implements exactly that. A natural spline through the same knots differs on the walker_knee_r axes by "
      "up to " + ", ".join("%s %.2g %s" % (k, v, "rad" if k.startswith("rot") else "m")
                           for k, v in ctx["spline_nat"].items())
      + " (about 0.1 mm at the toes): far above a 1e-12 test tolerance, so a C++ reproduction of "
      "`rajagopal_neck_fk_reference.txt` must use the FMM end conditions.")
    w("")
    pm = seed.bodies["patella_r"]["mass"]
    total = sum(b["mass"] for b in seed.bodies.values())
    w("### 3. Patellae dropped")
    w("")
    w("`patella_r`/`patella_l` (patellofemoral joints, coordinates `knee_angle_X_beta` = knee_angle_X through "
      "CoordinateCouplerConstraints) carry no marker in either source model (checked), so they and their joints are "
      "left out. Mass lost: %s kg each, %.2f %% of the model's %.3f kg; no effect on any marker." %
      (fnum(pm), 200.0 * pm / total, total))
    w("")
    w("### 4. Smaller things")
    w("")
    w("- Neck defaults: the seed stores " + ", ".join("%s = %s" % (c, fnum(v)) for c, v in ctx["tiny_defaults"])
      + " (numerical residue of a fit); they are treated as 0 and not listed in `[coordinates.default]`.")
    w("- `head_torso` translations are MultiplierFunction(scale %s) of Constant 0 (OpenSim's scaling wrapper): "
      "identically 0, nothing lost." % fnum(seed.joint_of_child["head"]["axes"][3]["func"].scale))
    w("- Orientation of offset frames is exact: where F and M have identical Euler triples (Rajagopal's convention for "
      "pin joints) the product R_PF R_MB is written as exact identity; elsewhere the matrix product is converted to "
      "rpy and checked to round-trip to 1e-14.")
    w("- Limits of the mimic joints are the image of the knee range (URDF requires a limit on a revolute joint).")
    w("- KDL's URDF parser ignores `<mimic>` (treats them as independent joints) and DART 6.12's loader only adds a "
      "mimic actuator that its constraint solver enforces in simulation (setPositions leaves them alone); urdfdom "
      "reads them. mmc's "
      "URDF reader applies them.")
    w("- The seed's fitter scales each hand uniformly (nimble `setScaleGroupUniformScaling(hand)`); the sidecar has "
      "no key for that, so `hand_X` is an ordinary 3-factor group here.")
    w("")
    w("## Sidecar (`rajagopal_neck.toml`)")
    w("")
    w("- `locked`: " + ", ".join(ctx["locked"]) + " (the seed's `<locked>true</locked>`).")
    w("- `[coordinates.default]`: " + ", ".join("%s = %s" % (c, fnum(v)) for c, v in ctx["defaults"])
      + " (OpenSim Y-up height, i.e. along `ground_opensim` Y = world Z).")
    w("- `[scale_groups]`: one group per body, left and right separate, except `forearm_X` = ulna_X + radius_X "
      "(the seed's fitter groups them: `autogroupSymmetricPrefixes(\"ulna\", \"radius\")`; it also groups left with "
      "right, which mmc does not). Massless links are in no group.")
    w("- `[couplings.<joint>]`: for each of the 8 knee mimic joints, OpenSim's exact function of the knee angle "
      "(`function = \"simm_spline\"`, knots `x`, values `y`, in the URDF joint's axis convention; a "
      "MultiplierFunction's scale is folded into `y`). mmc replaces the URDF's linear `<mimic>` by it. Not scaled: "
      "mmc does not scale prismatic joints, so the knee's spline translations (at most 7 mm) keep their unscaled "
      "size on a scaled femur (OpenSim scales them with the femur; the difference is at most 7 mm x 0.15, about 1 mm, for scale factors "
      "within 0.85-1.15).")
    w("")
    w("## Marker sets")
    w("")
    kinds = {}
    for m in ctx["movi_markers"]:
        kinds[m.kind] = kinds.get(m.kind, 0) + 1
    tracking = [m.name for m in ctx["movi_markers"] if m.kind == "tracking"]
    w("**MOVI_87**: 83 seed markers through the renaming above, in bml_movi_87 order. The seed's "
      + " and ".join("`%s`" % n for n in ctx["seed_unused"])
      + " (humerus origins = shoulder joint centres, `fixed` false) are not MOVI keypoints and are left out; "
      "lsho/rsho are the seed's LShoulder/RShoulder on the torso. Four keypoints the seed lacks are added:")
    w("")
    for m in ctx["movi_markers"]:
        if m.source.startswith("added"):
            w("- `%s` on `%s` at (%s): %s" % (m.name, m.body, ", ".join("%.5f" % v for v in
                                                                         vsub(m.osim_offset, shifts[m.body])),
                                               m.source[len("added: "):]))
    w("")
    w("The wrist centre is expressed in the radius, the body of the two wrist markers it is made from (the wrist is "
      "locked in the seed, so radius and hand move together anyway). The hand centre is the hand's mass centre, on "
      "the hand's long axis about 7 cm distal to the hand origin (the radius-hand joint), roughly mid-palm.")
    w("")
    w("Kinds: %d anatomical, %d tracking. Tracking (seed `fixed` false: soft tissue): %s. The four added points are "
      "anatomical. Weights: 1.0 for all (no IK task weights ship with the seed)." %
      (kinds.get("anatomical", 0), kinds.get("tracking", 0), ", ".join(tracking)))
    w("")
    halpe_flags = {}
    for m in ctx["halpe_markers"]:
        osim_name = "CHip" if m.name == "Hip" else m.name
        halpe_flags[m.name] = halpe.marker_by_name[osim_name]["fixed"]
    w("**HALPE_26**: the 22 markers of the Halpe model, in halpe26 order, named by keypoint (halpe26.txt spells "
      "index 14 `Rknee`; Pose2Sim and the .osim use `RKnee`, used here). Keypoint `Hip` (mid-hip) is the model's "
      "`CHip` (joint_renamer maps 'Pelvis' to it). No marker for %s (not in the Halpe model, nor in Pose2Sim's "
      "models). The Halpe model has no head body: its `Nose` and `Head` (head top) sit on the torso; here they are "
      "on `head`, at the same place at neutral neck (re-expressed with the exact FK at the zero pose). The Halpe "
      "`Neck` stays on the torso (it is below the neck joint). `RAnkle`/`LAnkle` are on the tibia in this model and "
      "were re-expressed for the tibia's origin move. All Halpe-derived markers are anatomical (detector keypoints "
      "are landmarks or joint centres; in the .osim %d of them have `fixed` true, %s none, %s no flag)."
      % (", ".join(ctx["halpe_missing"]), len([f for f in halpe_flags.values() if f is True]),
         len([f for f in halpe_flags.values() if f is False]),
         ", ".join("`%s`" % n for n, f in halpe_flags.items() if f is None) or "none"))
    w("")
    w("**BODY_25B** and **COCO_17**: the Halpe markers by keypoint name (same offsets). BODY_25B 17 `Neck` "
      "(OpenPose's UpperNeck) and 18 `Head` (HeadTop) use Halpe `Neck` and `Head`; OpenPose's upper neck is "
      "probably somewhat higher than Halpe's neck point (not measured). No Halpe counterpart and no marker: "
      "BODY_25B %s; COCO_17 %s. They remain in the keypoint sets (detectors output them) but have no model marker; "
      "no position was invented for them." % (", ".join(ctx["body25b_missing"]), ", ".join(ctx["coco17_missing"])))
    w("")
    # MOVI vs Halpe correspondences
    mm = {m.name: m for m in ctx["movi_markers"]}
    hm = {m.name: m for m in ctx["halpe_markers"]}
    pairs = [("rhip", "RHip"), ("rkne", "RKnee"), ("rank", "RAnkle"), ("rhee", "RHeel"), ("rtoe", "RBigToe"),
             ("rsho", "RShoulder"), ("relb", "RElbow"), ("rwri", "RWrist"), ("pelv", "Hip"), ("thor", "Neck"),
             ("head", "Head")]
    x0 = seed.body_transforms({})
    rows = []
    for a, b in pairs:
        pa = tf_apply(x0[mm[a].body], mm[a].osim_offset)
        pb = tf_apply(x0[hm[b].body], hm[b].osim_offset)
        rows.append(("`%s` (%s)" % (a, mm[a].body), "`%s` (%s)" % (b, hm[b].body),
                     "%.1f" % (vnorm(vsub(pa, pb)) * 1000)))
    w("The two sources place the 'same' joint points differently (distance at the zero pose):")
    w("")
    w(md_table(["MOVI", "Halpe", "distance (mm)"], rows))
    w("")
    def centre_dist(marker, joint_name):
        """Distance (mm) at the zero pose from a MOVI or Halpe marker to a joint centre (origin of F)."""
        mk = mm.get(marker) or hm[marker]
        jt = [j for j in seed.joints if j["name"] == joint_name][0]
        centre = tf_apply(x0[jt["parent"]], jt["p_PF"])
        return vnorm(vsub(tf_apply(x0[mk.body], mk.osim_offset), centre)) * 1000.0

    w("## Keypoint sets (`models/keypoints/`)")
    w("")
    w("`keypoints` in detector output order; `left_right` = every l*/r* (L*/R*) twin pair; `limbs` = joint centre to "
      "joint centre along one bony segment, for a skeleton-consistency loss on reconstructed keypoints: MOVI "
      "hip-knee, knee-ankle, ankle-foot, shoulder-elbow, elbow-wrist, wrist-hand per side and hip-hip; detector sets "
      "shoulder-elbow, elbow-wrist, hip-knee, knee-ankle per side, hip-hip and, where present, ankle-heel and "
      "big toe-small toe. Chosen anatomically. How much these distances vary *in this model* over 2000 random poses "
      "within all limits. It shows where the model's virtual-joint markers sit off the model's joint centres: at "
      "the zero pose the seed's `rhip` is %.0f mm from the hip joint centre (Halpe `RHip` %.0f mm), `rsho` %.0f mm "
      "from the shoulder joint centre (Halpe `RShoulder` %.0f mm), so e.g. hip-knee varies by %.0f mm in the model. "
      "Real keypoint data need not behave like this, which is why the pairs are chosen anatomically:"
      % (centre_dist("rhip", "hip_r"), centre_dist("RHip", "hip_r"), centre_dist("rsho", "acromial_r"),
         centre_dist("RShoulder", "acromial_r"), ctx["movi_limb_var"][("rhip", "rkne")][0]))
    w("")
    rows = [("%s-%s" % p, "%.1f" % v[1], "%.1f" % v[0]) for p, v in list(ctx["movi_limb_var"].items()) +
            list(ctx["det_limb_var"].items())]
    w(md_table(["pair", "length at zero pose (mm)", "variation max-min (mm)"], rows))
    w("")
    w("## FK reference (`tests/data/rajagopal_neck_fk_reference.txt`)")
    w("")
    w("Lines: `coordinates` (the 40 independent URDF joints in document order), `markers` (the 87 MOVI names), then "
      "8 x (`pose` 40 values, `exact` 87 x 3 world positions in m). Poses are uniform random within the limits (also "
      "for locked coordinates; FK ignores locks), seed 42; poses 0-3 have both knees at 0. `exact` uses the exact "
      "OpenSim semantics (splines with FMM end conditions), world = Rx(+90 deg) * OpenSim ground. URDF minus exact, "
      "worst marker per pose: " + "; ".join("%d: knees %.1f/%.1f deg -> %.3g m" % (i, r, l, d)
                                              for i, (r, l, d) in enumerate(ctx["ref_knees"])) + ".")
    w("")
    w("## Loading")
    w("")
    w("The URDF is well-formed XML (the script re-reads it and repeats the FK check from the printed numbers). It was "
      "also parsed with urdfdom (`urdf::parseURDF`: %d links, %d joints, %d mimic) and kdl_parser (KDL tree of %d "
      "segments; KDL's FK ground -> toes_r at q = 0 matched the script's) in a throwaway program outside the "
      "repository." % (n_links, len(urdf.joints), n_mimic, n_links - 1))
    w("")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
