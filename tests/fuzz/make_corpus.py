#!/usr/bin/env python3
"""Writes the seed corpora of the libFuzzer targets (tests/fuzz/corpus/<target>/).

Run once and commit the result:  python3 tests/fuzz/make_corpus.py [--out DIR]

Each corpus holds small valid files of its format, written here from the format's description
(core/ply.h, core/mesh_io.h, core/sequence.h, export/c3d.h, core/landmarks_file.h,
select/feature_points_file.h, capture/session.h, capture/camera_rig.h), and known bad inputs
kept as regression cases (bad_*; bad_fuzzed_* are the minimized reproducers of what fuzzing
found, each fixed). Files are a few KB, except the deeply nested JSON/YAML inputs (40 000 to
100 000 levels: 40-100 KB each, brackets left unclosed to keep them small). A reproducer of a
finding not fixed yet is named finding_* (scripts/fuzz.sh --skip-findings leaves those out of
the seeds); rename it to bad_fuzzed_* with its fix. Files already in a corpus folder and not written here are left in place.
"""
import argparse
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

# ---------------------------------------------------------------------------------------------
# PLY

TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def ply_ascii(vertices=TETRA_V, faces=TETRA_F, vertex_props="property float x\nproperty float y\n"
              "property float z\n", vertex_rows=None, face_rows=None, extra_header=""):
    header = ("ply\nformat ascii 1.0\ncomment facecap fuzz seed\n"
              f"element vertex {len(vertices)}\n{vertex_props}"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\n"
              f"{extra_header}end_header\n")
    if vertex_rows is None:
        vertex_rows = [" ".join(repr(c) for c in v) for v in vertices]
    if face_rows is None:
        face_rows = [f"{len(f)} " + " ".join(str(i) for i in f) for f in faces]
    return (header + "\n".join(vertex_rows) + "\n" + "\n".join(face_rows) + "\n").encode()


def ply_binary(vertices=TETRA_V, faces=TETRA_F, big_endian=False, count_type="uchar"):
    e = ">" if big_endian else "<"
    name = "binary_big_endian" if big_endian else "binary_little_endian"
    header = (f"ply\nformat {name} 1.0\nelement vertex {len(vertices)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list {count_type} int vertex_indices\n"
              "end_header\n").encode()
    count_fmt = {"uchar": "B", "int": "i", "ushort": "H"}[count_type]
    body = b"".join(struct.pack(e + "3f", *v) for v in vertices)
    body += b"".join(struct.pack(e + count_fmt + f"{len(f)}i", len(f), *f) for f in faces)
    return header + body


def ply_corpus():
    c = {}
    c["valid_ascii_tetrahedron.ply"] = ply_ascii()
    c["valid_binary_le_tetrahedron.ply"] = ply_binary()
    c["valid_binary_be_tetrahedron.ply"] = ply_binary(big_endian=True)
    c["valid_binary_int_counts.ply"] = ply_binary(count_type="int")
    # Extra vertex properties as facecap writes them (H, K, hk_class, segment, colours).
    props = ("property float x\nproperty float y\nproperty float z\nproperty float H\n"
             "property float K\nproperty uchar hk_class\nproperty int segment\n"
             "property uchar red\nproperty uchar green\nproperty uchar blue\n")
    rows = [f"{v[0]} {v[1]} {v[2]} 0.5 -0.25 {i % 9} {i} 200 100 50" for i, v in enumerate(TETRA_V)]
    c["valid_ascii_properties.ply"] = ply_ascii(vertex_props=props, vertex_rows=rows)
    # A square pyramid: one quad (triangulated by the reader) and four triangles.
    pyr_v = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0.5, 0.5, 1)]
    pyr_f = [(0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]
    c["valid_ascii_quad_pyramid.ply"] = ply_ascii(pyr_v, pyr_f)
    # A point cloud (COLMAP's fused.ply: no faces) with normals.
    cloud = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
             "end_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n")
    c["valid_point_cloud.ply"] = cloud.encode()

    good = ply_ascii().decode()
    c["bad_elemenX_vertex.ply"] = good.replace("element vertex", "elemenX vertex").encode()
    c["bad_property_before_element.ply"] = good.replace(
        "comment facecap fuzz seed\n", "comment facecap fuzz seed\nproperty float w\n").encode()
    c["bad_format_nan.ply"] = ply_binary().replace(b"binary_little_endian 1.0",
                                                   b"binary_little_endian NaN")
    c["bad_count_abc.ply"] = good.replace("element vertex 4", "element vertex abc").encode()
    c["bad_count_empty.ply"] = good.replace("element vertex 4", "element vertex").encode()
    c["bad_count_4294967296.ply"] = ply_binary().replace(b"element vertex 4",
                                                         b"element vertex 4294967296")
    c["bad_count_huge.ply"] = ply_binary().replace(b"element face 4",
                                                   b"element face 99999999999999999999999")
    c["bad_count_2147483647_binary.ply"] = ply_binary().replace(b"element face 4",
                                                                b"element face 2147483647")
    c["bad_no_end_header.ply"] = good.replace("end_header\n", "").encode()
    c["bad_no_z.ply"] = ply_ascii(vertex_props="property float x\nproperty float y\n",
                                  vertex_rows=[f"{v[0]} {v[1]}" for v in TETRA_V])
    c["bad_face_2_corners.ply"] = ply_ascii(faces=TETRA_F[:3] + [(1, 2)])
    c["bad_index_negative.ply"] = ply_ascii(faces=TETRA_F[:3] + [(1, 2, -1)])
    c["bad_index_out_of_range.ply"] = ply_ascii(faces=TETRA_F[:3] + [(1, 2, 4)])
    c["bad_index_2147483647.ply"] = ply_ascii(faces=TETRA_F[:3] + [(1, 2, 2147483647)])
    c["bad_index_2147483647_binary.ply"] = ply_binary(faces=TETRA_F[:3] + [(1, 2, 2147483647)])
    c["bad_index_repeated.ply"] = ply_ascii(faces=TETRA_F[:3] + [(1, 1, 3)])
    c["bad_vertex_nan.ply"] = ply_ascii(vertex_rows=["0 0 0", "nan 0 0", "0 1 0", "0 0 1"])
    c["bad_vertex_inf_binary.ply"] = ply_binary(
        vertices=[(0, 0, 0), (math.inf, 0, 0), (0, 1, 0), (0, 0, 1)])
    c["bad_truncated_binary.ply"] = ply_binary()[:-7]
    c["bad_list_count_255.ply"] = ply_binary()[:-17] + struct.pack("<B", 255) + b"\0" * 16
    c["bad_header_only.ply"] = b"ply\nformat ascii 1.0\nend_header\n"
    c["bad_empty.ply"] = b""
    c["bad_not_ply.ply"] = b"solid cube\nfacet normal 0 0 1\n"
    c["bad_char_property.ply"] = ply_ascii(
        vertex_props="property float x\nproperty float y\nproperty float z\nproperty char c\n",
        vertex_rows=[f"{v[0]} {v[1]} {v[2]} -300" for v in TETRA_V])
    c["bad_nonmanifold.ply"] = ply_ascii(
        vertices=TETRA_V + [(1, 1, 1)], faces=TETRA_F + [(1, 2, 4), (2, 1, 0)])
    # Found by fuzzing: OpenMesh reads binary coordinates only as float or double; an int32 z
    # put it out of step with the bytes and a list length of millions made it allocate gigabytes.
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
              "property float x\nproperty float y\nproperty int32 z\n"
              "element face 4\nproperty list int int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<2fi", v[0], v[1], int(v[2])) for v in TETRA_V)
    body += b"".join(struct.pack(f"<i{len(f)}i", len(f), *f) for f in TETRA_F)
    c["bad_int32_z_binary.ply"] = header + body
    return c


# ---------------------------------------------------------------------------------------------
# OBJ

def obj_text(vertices=TETRA_V, faces=TETRA_F, extra=""):
    lines = ["# facecap fuzz seed"] + [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    return ("\n".join(lines) + "\n" + extra).encode()


def obj_corpus():
    c = {}
    c["valid_tetrahedron.obj"] = obj_text()
    c["valid_slashes.obj"] = (
        "o tetra\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
        "vn 1 0 0\nusemtl skin\ns 1\nf 1/1/1 3/3/1 2/2/1\nf 1//2 2//2 4//2\nf 1/1 4/2 3/3\n"
        "f 2/2/1 3/3/1 4/1/1\n").encode()
    c["valid_quad_pyramid_crlf.obj"] = obj_text(
        [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0.5, 0.5, 1)],
        [(0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]).replace(b"\n", b"\r\n")
    c["valid_vertex_colors.obj"] = ("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\n"
                                    "v 0 0 1 1 1 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n").encode()
    good = obj_text().decode()
    c["bad_vertex_nan.obj"] = good.replace("v 1.0 0.0 0.0", "v nan 0.0 0.0").encode()
    c["bad_vertex_inf.obj"] = good.replace("v 1.0 0.0 0.0", "v 1e999 0.0 0.0").encode()
    c["bad_vertex_hex.obj"] = good.replace("v 1.0 0.0 0.0", "v 0x1p0 0.0 0.0").encode()
    c["bad_index_negative.obj"] = good.replace("f 2 3 4", "f -1 -2 -3").encode()
    c["bad_index_zero.obj"] = good.replace("f 2 3 4", "f 0 2 3").encode()
    c["bad_index_2147483647.obj"] = good.replace("f 2 3 4", "f 2 3 2147483647").encode()
    c["bad_index_out_of_range.obj"] = good.replace("f 2 3 4", "f 2 3 5").encode()
    c["bad_index_12_digits.obj"] = good.replace("f 2 3 4", "f 2 3 999999999999").encode()
    c["bad_face_2_corners.obj"] = good.replace("f 2 3 4", "f 2 3").encode()
    c["bad_face_1_corner.obj"] = good.replace("f 2 3 4", "f 2").encode()
    c["bad_face_0_corners.obj"] = good.replace("f 2 3 4", "f").encode()
    c["bad_face_4_slashes.obj"] = good.replace("f 2 3 4", "f 2/1/1/1 3 4").encode()
    c["bad_texcoord_out_of_range.obj"] = good.replace("f 2 3 4", "vt 0 0\nf 2/2 3/1 4/1").encode()
    c["bad_vertex_2_numbers.obj"] = good.replace("v 1.0 0.0 0.0", "v 1.0 0.0").encode()
    c["bad_empty.obj"] = b""
    c["bad_no_faces.obj"] = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
    # Findings: a face corner that is only a sign (std::stoll throws std::invalid_argument in
    # CheckObj), a vertex colour outside [0, 1] (OpenMesh's colour cast to uchar overflows: UB).
    c["bad_fuzzed_face_corner_sign_only.obj"] = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 - 3\n"
    c["bad_fuzzed_vertex_color_160.obj"] = b"v 0 0 0 0 160 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    return c


# ---------------------------------------------------------------------------------------------
# PC2: "POINTCACHE2\0", int32 version 1, int32 points, float start, float rate, int32 samples.

def pc2(points=4, samples=3, start=1.0, rate=30.0, version=1, values=None, magic=b"POINTCACHE2\0"):
    head = magic + struct.pack("<iiffi", version, points, start, rate, samples)
    if values is None:
        values = [0.1 * i for i in range(points * samples * 3)]
    return head + struct.pack(f"<{len(values)}f", *values)


def pc2_corpus():
    c = {}
    c["valid_4_points_3_frames.pc2"] = pc2()
    c["valid_1_point_1_frame.pc2"] = pc2(1, 1, start=0.0, rate=24.0)
    c["bad_version_2.pc2"] = pc2(version=2)
    c["bad_magic.pc2"] = pc2(magic=b"POINTCACHE3\0")
    c["bad_zero_points.pc2"] = pc2(points=0, values=[])
    c["bad_negative_samples.pc2"] = pc2(samples=-3, values=[])
    c["bad_truncated.pc2"] = pc2()[:-5]
    c["bad_truncated_header.pc2"] = pc2()[:20]
    c["bad_huge_counts.pc2"] = pc2(points=2147483647, samples=2147483647, values=[0.0] * 12)
    c["bad_huge_points.pc2"] = pc2(points=100000000, samples=1, values=[0.0] * 12)
    c["bad_nan_value.pc2"] = pc2(values=[0.0] * 17 + [math.nan] + [0.0] * 18)
    c["bad_nan_start.pc2"] = pc2(start=math.nan, rate=math.inf)
    c["bad_empty.pc2"] = b""
    return c


# ---------------------------------------------------------------------------------------------
# C3D (export/c3d.h): the layout export/c3d.cc writes, with knobs for the bad variants.

def i16(v):
    return struct.pack("<H", v & 0xFFFF)


def f32(v):
    return struct.pack("<f", v)


class Params:
    def __init__(self):
        self.records = []  # (bytes, offset position inside the record)

    def group(self, gid, name, desc):
        rec = bytes([len(name), (-gid) & 0xFF]) + name.encode()
        at = len(rec)
        rec += i16(0) + bytes([len(desc)]) + desc.encode()
        self.records.append([rec, at])

    def param(self, gid, name, ptype, dims, data, desc=""):
        rec = bytes([len(name), gid]) + name.encode()
        at = len(rec)
        rec += i16(0) + bytes([ptype & 0xFF, len(dims)]) + bytes(dims) + data
        rec += bytes([len(desc)]) + desc.encode()
        self.records.append([rec, at])

    def int16(self, gid, name, values, scalar=True, desc=""):
        data = b"".join(i16(v) for v in values)
        self.param(gid, name, 2, [] if scalar else [len(values)], data, desc)

    def float(self, gid, name, value, desc=""):
        self.param(gid, name, 4, [], f32(value), desc)

    def string(self, gid, name, value, desc=""):
        self.param(gid, name, -1, [len(value)], value.encode(), desc)

    def strings(self, gid, name, values, length, desc=""):
        data = b"".join(v.ljust(length).encode() for v in values)
        self.param(gid, name, -1, [length, len(values)], data, desc)

    def section(self, blocks=None, processor=84, self_offset_at=None):
        out = b""
        for k, (rec, at) in enumerate(self.records):
            last = k == len(self.records) - 1
            offset = 0 if last else len(rec) - at
            if self_offset_at == k:
                offset = -at  # points at the record's own start
            rec = rec[:at] + i16(offset) + rec[at + 2:]
            out += rec
        total = 4 + len(out)
        n = (total + 511) // 512 if blocks is None else blocks
        sec = bytes([1, 0x50, n, processor]) + out
        return sec.ljust(max(n, 1) * 512, b"\0"), n


def c3d(points=3, frames=4, rate=30.0, param_rate=None, first=1, scale=-1.0, used=None,
        used_record=None, data_start_record=None, self_offset_at=None, truncate=None,
        header_frames=None, integer_data=False, processor=84, analog=0):
    labels = [f"P{i + 1}" for i in range(points)]

    def build(data_start):
        p = Params()
        p.group(1, "POINT", "3D point parameters")
        if used_record == "no_data":
            p.param(1, "USED", 2, [0], b"")
        elif used_record == "one_byte":
            p.param(1, "USED", 1, [], bytes([points]))
        elif used_record == "char":
            p.param(1, "USED", -1, [1], b"3")
        else:
            p.int16(1, "USED", [points if used is None else used])
        p.int16(1, "FRAMES", [frames])
        p.float(1, "SCALE", scale)
        p.float(1, "RATE", rate if param_rate is None else param_rate)
        if data_start_record == "no_data":
            p.param(1, "DATA_START", 2, [0], b"")
        else:
            p.int16(1, "DATA_START", [data_start])
        p.string(1, "UNITS", "mm")
        p.strings(1, "LABELS", labels, 4)
        p.strings(1, "DESCRIPTIONS", [f"vertex {i}" for i in range(points)], 10)
        p.group(2, "ANALOG", "Analog data parameters")
        p.int16(2, "USED", [0])
        p.float(2, "RATE", 0.0)
        p.group(3, "TRIAL", "Trial parameters")
        p.int16(3, "ACTUAL_START_FIELD", [first, 0], scalar=False)
        p.int16(3, "ACTUAL_END_FIELD", [first + frames - 1, 0], scalar=False)
        p.float(3, "CAMERA_RATE", rate)
        p.group(4, "MANUFACTURER", "Software that wrote the file")
        p.string(4, "COMPANY", "facecap")
        p.string(4, "SOFTWARE", "facecap fuzz seed")
        return p.section(processor=processor, self_offset_at=self_offset_at)

    sec, n = build(0)
    data_start = 2 + n
    sec, n = build(data_start)
    last = first + (frames if header_frames is None else header_frames) - 1
    h = bytes([2, 0x50]) + i16(points) + i16(analog) + i16(first) + i16(last) + i16(0)
    h += f32(scale) + i16(data_start) + i16(0) + f32(rate)
    h = h.ljust(2 * 147, b"\0") + i16(0) + i16(0) + i16(0x3039) + i16(0)
    h = h.ljust(512, b"\0")
    data = b""
    for f in range(frames):
        for i in range(points):
            xyz = (10.0 * i, -5.0 * f, 600.0 + f)
            invalid = (i == points - 1 and f == 1)
            if integer_data:
                data += b"".join(i16(0 if invalid else int(v)) for v in xyz)
                data += i16(0xFFFF if invalid else 0)
            else:
                data += b"".join(f32(0.0 if invalid else v) for v in xyz)
                data += f32(-1.0 if invalid else 0.0)
    data = data.ljust((len(data) + 511) // 512 * 512, b"\0")
    out = h + sec + data
    return out if truncate is None else out[:truncate]


def c3d_corpus():
    c = {}
    c["valid_3_points_4_frames.c3d"] = c3d()
    c["valid_integer_data.c3d"] = c3d(scale=0.1, integer_data=True)
    c["valid_first_frame_5_rate_59_94.c3d"] = c3d(points=2, frames=3, first=5, rate=59.94)
    c["bad_point_used_no_data.c3d"] = c3d(used_record="no_data")
    c["bad_point_used_one_byte.c3d"] = c3d(used_record="one_byte")
    c["bad_point_used_char.c3d"] = c3d(used_record="char")
    c["bad_point_used_65535.c3d"] = c3d(used=65535)
    c["bad_data_start_no_data.c3d"] = c3d(data_start_record="no_data")
    c["bad_offset_points_at_itself.c3d"] = c3d(self_offset_at=2)
    c["bad_frame_rate_0.c3d"] = c3d(rate=0.0)
    c["bad_frame_rate_nan.c3d"] = c3d(rate=math.nan)
    c["bad_frame_rate_minus_30.c3d"] = c3d(rate=-30.0)
    c["bad_param_rate_inf.c3d"] = c3d(param_rate=math.inf)
    c["bad_scale_nan.c3d"] = c3d(scale=math.nan)
    c["bad_processor_85.c3d"] = c3d(processor=85)
    c["bad_truncated_data.c3d"] = c3d(truncate=512 * 3 + 20)
    c["bad_truncated_header.c3d"] = c3d(truncate=300)
    c["bad_truncated_parameters.c3d"] = c3d(truncate=512 + 100)
    c["bad_65535_frames.c3d"] = c3d(header_frames=65535)
    c["bad_analog_65535.c3d"] = c3d(analog=65535)
    return c


# ---------------------------------------------------------------------------------------------
# landmarks.json and feature_points.json

def landmarks_corpus():
    c = {}
    c["valid_landmarks.json"] = (
        '{"mm_per_unit": 1.0, "landmarks": [\n'
        ' {"name": "endocanthion_left", "vertex": 133, "position": [31.5, 2.0, 18.25]},\n'
        ' {"name": "endocanthion_right", "vertex": 362, "position": [-31.5, 2.0, 18.25]},\n'
        ' {"name": "pronasale", "vertex": 1},\n'
        ' {"name": "subnasale", "position": [0.0, -20.5, 30.0]}]}\n').encode()
    c["valid_no_scale.json"] = b'{"landmarks": [{"name": "gnathion", "vertex": 152}]}'
    c["valid_empty_list.json"] = b'{"landmarks": []}'
    c["bad_vertex_4294967301.json"] = b'{"landmarks": [{"name": "a", "vertex": 4294967301}]}'
    c["bad_vertex_negative.json"] = b'{"landmarks": [{"name": "a", "vertex": -1}]}'
    c["bad_vertex_fraction.json"] = b'{"landmarks": [{"name": "a", "vertex": 1.5}]}'
    c["bad_vertex_string.json"] = b'{"landmarks": [{"name": "a", "vertex": "1"}]}'
    c["bad_1e400.json"] = b'{"mm_per_unit": 1e400, "landmarks": [{"name": "a", "vertex": 1}]}'
    c["bad_position_1e400.json"] = b'{"landmarks": [{"name": "a", "position": [1e400, 0, 0]}]}'
    c["bad_position_2_values.json"] = b'{"landmarks": [{"name": "a", "position": [1, 0]}]}'
    c["bad_neither_vertex_nor_position.json"] = b'{"landmarks": [{"name": "a"}]}'
    c["bad_no_name.json"] = b'{"landmarks": [{"vertex": 3}]}'
    c["bad_duplicate_keys.json"] = b'{"landmarks": [{"name": "a", "vertex": 1, "vertex": 2}]}'
    c["bad_duplicate_top_keys.json"] = b'{"landmarks": [], "landmarks": [{"name": "a"}]}'
    c["bad_mm_per_unit_negative.json"] = b'{"mm_per_unit": -2, "landmarks": []}'
    c["bad_not_object.json"] = b'[1, 2, 3]'
    c["bad_truncated.json"] = b'{"landmarks": [{"name": "a", "vert'
    c["bad_empty.json"] = b''
    c["bad_nested_100000.json"] = b'{"landmarks": ' + b'[' * 100000
    c["bad_nested_objects_1000.json"] = b'{"a":' * 1000 + b'1' + b'}' * 1000
    return c


def feature_points_corpus():
    c = {}
    c["valid_feature_points.json"] = (
        '{"requested": 4, "strategy": "paper", "quota": "area", "mm_per_unit": 1.0,\n'
        ' "points": [\n'
        '  {"vertex": 133, "role": "landmark", "segment": 4, "name": "endocanthion_left",\n'
        '   "position": [31.5, 2.0, 18.25]},\n'
        '  {"vertex": 7, "role": "deepest", "segment": 1, "position": [0.0, 1.0, 2.0]},\n'
        '  {"vertex": 8, "role": "edge", "segment": 2},\n'
        '  {"vertex": 9, "role": "farthest"}],\n'
        ' "segments": [{"id": 1, "vertices": 120}, {"id": 2, "vertices": 80}]}\n').encode()
    long_name = "x" * 40
    c["valid_long_and_repeated_names.json"] = (
        '{"points": [{"vertex": 1, "role": "landmark", "name": "' + long_name + '"},'
        ' {"vertex": 2, "role": "landmark", "name": "pronasale"},'
        ' {"vertex": 3, "role": "landmark", "name": "pronasale"}, {"vertex": 4}]}').encode()
    c["bad_no_points.json"] = b'{"strategy": "paper"}'
    c["bad_vertex_twice.json"] = b'{"points": [{"vertex": 1}, {"vertex": 1}]}'
    c["bad_vertex_negative.json"] = b'{"points": [{"vertex": -4}]}'
    c["bad_vertex_4294967301.json"] = b'{"points": [{"vertex": 4294967301}]}'
    c["bad_vertex_fraction.json"] = b'{"points": [{"vertex": 2.5}]}'
    c["bad_position_nan_string.json"] = b'{"points": [{"vertex": 2, "position": ["nan", 0, 0]}]}'
    c["bad_1e400.json"] = b'{"mm_per_unit": 1e400, "points": [{"vertex": 1}]}'
    c["bad_duplicate_keys.json"] = b'{"points": [{"vertex": 1, "vertex": 2}]}'
    c["bad_points_not_list.json"] = b'{"points": {"vertex": 1}}'
    c["bad_segment_string.json"] = b'{"points": [{"vertex": 1, "segment": "4"}]}'
    c["bad_nested_1000.json"] = b'{"points": ' + b'[' * 1000 + b']' * 1000 + b'}'
    c["bad_empty.json"] = b''
    return c


# ---------------------------------------------------------------------------------------------
# session.yaml (capture/session.h) and rig.yaml (capture/camera_rig.h, OpenCV FileStorage)

SESSION_BOARD = """session:
  name: take_1
  length_unit: mm
  frames_per_second: 30
cameras:
  - name: cam00
    video: videos/cam00.avi
    calibration_video: videos/calibration/cam00.avi
  - name: cam01
    video: videos/cam01.avi
    calibration_video: videos/calibration/cam01.avi
calibration:
  board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 30, marker_mm: 22,
          dictionary: DICT_5X5_100}
sync:
  method: flash
frames:
  first: 4
  count: 60
capture:
  calibration:
    max_rms_px: 1.0
reconstruct:
  stereo:
    min_depth_mm: 350
    max_depth_mm: 650
  tracking:
    flow_preset: fine
landmarks:
  frames: 6
select:
  selection:
    num_points: 500
    strategy: paper
    quota: area
"""

SESSION_RIG = """# a session with a calibrated rig
session: {name: synth, length_unit: mm}
cameras:
  - {name: cam00, video: /abs/cam00.avi}
  - {name: cam01, video: videos/cam01.avi}
  - {name: cam02, video: videos/cam02.avi}
calibration:
  rig: ground_truth/rig.yaml
sync: {method: none}
frames: {first: 0}
ground_truth: ground_truth
export:
  formats: c3d,pc2
"""


def session_corpus():
    c = {}
    c["valid_board.yaml"] = SESSION_BOARD.encode()
    c["valid_rig.yaml"] = SESSION_RIG.encode()
    c["valid_anchor.yaml"] = (
        "cameras:\n  - &c0 {name: a, video: a.avi}\n  - {name: b, video: b.avi}\n"
        "calibration: {rig: rig.yaml}\nsync: {method: brightness}\n").encode()
    c["bad_nested_flow_40000.yaml"] = b"cameras: " + b"[" * 40000
    c["bad_nested_block_40000.yaml"] = b"cameras:\n" + b"- " * 40000 + b"x\n"
    c["bad_nested_map_flow_5000.yaml"] = b"a: " + b"{b: " * 5000
    c["bad_duplicate_keys.yaml"] = (SESSION_RIG + "sync: {method: flash}\n").encode()
    c["bad_duplicate_nested_keys.yaml"] = SESSION_RIG.replace(
        "frames: {first: 0}", "frames: {first: 0, first: 1}").encode()
    c["bad_frames_count_99999999999.yaml"] = SESSION_RIG.replace(
        "frames: {first: 0}", "frames: {first: 0, count: 99999999999}").encode()
    c["bad_frames_first_fraction.yaml"] = SESSION_RIG.replace(
        "frames: {first: 0}", "frames: {first: 0.5}").encode()
    c["bad_fps_nan.yaml"] = SESSION_RIG.replace(
        "length_unit: mm}", "length_unit: mm, frames_per_second: .nan}").encode()
    c["bad_one_camera.yaml"] = SESSION_RIG.replace(
        "  - {name: cam01, video: videos/cam01.avi}\n  - {name: cam02, video: videos/cam02.avi}\n",
        "").encode()
    c["bad_camera_twice.yaml"] = SESSION_RIG.replace("name: cam02", "name: cam01").encode()
    c["bad_board_and_rig.yaml"] = SESSION_BOARD.replace(
        "          dictionary: DICT_5X5_100}\n",
        "          dictionary: DICT_5X5_100}\n  rig: rig.yaml\n").encode()
    c["bad_unknown_key.yaml"] = (SESSION_RIG + "colour: blue\n").encode()
    c["bad_length_unit_cm.yaml"] = SESSION_RIG.replace("length_unit: mm", "length_unit: cm").encode()
    c["bad_not_valid_yaml.yaml"] = b"cameras: [a, b\ncalibration: {rig: 'x}\n"
    c["bad_empty.yaml"] = b""
    c["bad_scalar_root.yaml"] = b"42\n"
    c["bad_tab_indent.yaml"] = b"cameras:\n\t- name: a\n"
    # Aliases that expand to 10^8 nodes if followed (yaml-cpp shares them; the checker counts).
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    prev = "a"
    for name in "bcdefgh":
        laughs += f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]\n"
        prev = name
    c["bad_alias_expansion.yaml"] = laughs.encode()
    c["bad_stage_section_not_map.yaml"] = (SESSION_RIG + "reconstruct: 3\n").encode()
    # Finding: a map key that is not a scalar (YamlConfig::CheckKeys converts every key with
    # as<std::string>(), which throws YAML::TypedBadConversion).
    c["bad_fuzzed_non_scalar_key.yaml"] = b"? [a, b]\n: 1\n"
    c["bad_fuzzed_non_scalar_nested_key.yaml"] = b"session:\n  ? {name: x}\n  : 1\n"
    # The same in a stage section (pipeline/run_config.cc's ReadMap; with FACECAP_FUZZ_PIPELINE).
    c["bad_fuzzed_non_scalar_stage_key.yaml"] = b"select:\n  ? [a]\n  : 1\n"
    return c


def opencv_matrix(indent, rows, cols, values, dt="d"):
    pad = " " * indent
    data = ", ".join(repr(float(v)) for v in values)
    return (f"!!opencv-matrix\n{pad}rows: {rows}\n{pad}cols: {cols}\n{pad}dt: {dt}\n"
            f"{pad}data: [ {data} ]\n")


def rig_camera(name, tx=0.0, K=None, R=None, dist_shape=(1, 5), t_shape=(3, 1), rms=0.12,
               width=640, height=480):
    K = K or [800, 0, 320, 0, 800, 240, 0, 0, 1]
    R = R or [1, 0, 0, 0, 1, 0, 0, 0, 1]
    s = (f"   -\n      name: {name}\n      image_width: {width}\n      image_height: {height}\n"
         f"      K: " + opencv_matrix(9, 3, 3, K) +
         f"      distortion: " + opencv_matrix(9, dist_shape[0], dist_shape[1],
                                             [0.01, -0.02, 0.0, 0.0, 0.001]) +
         f"      R: " + opencv_matrix(9, 3, 3, R) +
         f"      t: " + opencv_matrix(9, t_shape[0], t_shape[1], [tx, 0.0, 500.0]))
    if rms is not None:
        s += f"      reprojection_rms_px: {rms}\n"
    return s


def rig_yaml(cameras, count=None, unit="mm"):
    n = len(cameras) if count is None else count
    return (f"%YAML:1.0\n---\nlength_unit: {unit}\ncamera_count: {n}\ncameras:\n" +
            "".join(cameras)).encode()


def rig_corpus():
    c = {}
    two = [rig_camera("cam00", -100.0), rig_camera("cam01", 100.0, rms=None)]
    c["valid_two_cameras.yaml"] = rig_yaml(two)
    c["valid_column_shapes.yaml"] = rig_yaml(
        [rig_camera("cam00", dist_shape=(5, 1), t_shape=(1, 3)), rig_camera("cam01", 50.0)])
    c["bad_count_mismatch.yaml"] = rig_yaml(two, count=3)
    c["bad_unit_cm.yaml"] = rig_yaml(two, unit="cm")
    c["bad_duplicate_names.yaml"] = rig_yaml([rig_camera("cam00"), rig_camera("cam00", 5.0)])
    c["bad_not_rotation.yaml"] = rig_yaml([rig_camera("cam00", R=[1, 0, 0, 0, 1, 0, 0, 0, 2])])
    c["bad_K_nan.yaml"] = rig_yaml([rig_camera("cam00", K=[math.nan, 0, 320, 0, 800, 240,
                                                           0, 0, 1])])
    c["bad_width_0.yaml"] = rig_yaml([rig_camera("cam00", width=0)])
    c["bad_K_2x2.yaml"] = rig_yaml([rig_camera("cam00").replace(
        "rows: 3\n         cols: 3\n         dt: d\n         data: [ 800.0",
        "rows: 2\n         cols: 2\n         dt: d\n         data: [ 800.0", 1)])
    c["bad_matrix_data_short.yaml"] = rig_yaml([rig_camera("cam00").replace(
        "data: [ 800.0, 0.0, 320.0,", "data: [", 1)])
    c["bad_matrix_dt_unknown.yaml"] = rig_yaml([rig_camera("cam00").replace("dt: d", "dt: q", 1)])
    # Finding: a matrix header announcing 40 000 x 40 000 doubles (12.8 GB) with nine values given
    # (cv::read allocates the matrix before it counts the data).
    c["bad_fuzzed_matrix_huge_rows_cols.yaml"] = rig_yaml([rig_camera("cam00").replace(
        "rows: 3\n         cols: 3", "rows: 40000\n         cols: 40000", 1)])
    # Findings inside cv::FileStorage::open, which ReadRigYaml calls after CheckYamlNesting: an
    # empty key at the end of the text makes OpenCV's YAML parser throw std::length_error (not a
    # cv::Exception), and a "----Y" line followed by bare dashes makes it loop for ever.
    c["bad_fuzzed_open_length_error.yaml"] = b"%YAML:1.0\n t: t\n :"
    c["bad_fuzzed_open_hang.yaml"] = b"%YAML:1.0\n----Y\n-\n-"
    # The same std::length_error with a value after the empty key, on an indented map (found
    # again after a first fix that checks the text before OpenCV parses it).
    c["bad_fuzzed_open_length_error_value.yaml"] = b"%YAML:1.0\n s: 2\n :1"
    c["bad_fuzzed_open_hang_2.yaml"] = b"%YAML:1.\n t: \x87\x87\n-  -\n\n"
    c["bad_matrix_negative_rows.yaml"] = rig_yaml([rig_camera("cam00").replace(
        "rows: 3", "rows: -3", 1)])
    c["bad_cameras_not_seq.yaml"] = b"%YAML:1.0\n---\ncamera_count: 1\ncameras: 3\n"
    c["bad_not_yaml.yaml"] = b"<?xml version=\"1.0\"?>\n<opencv_storage>\n</opencv_storage>\n"
    c["bad_no_header.yaml"] = b"camera_count: 0\ncameras: []\n"
    c["bad_empty.yaml"] = b""
    c["bad_nested_flow_40000.yaml"] = b"%YAML:1.0\n---\ncameras: " + b"[" * 40000
    c["bad_nested_block_40000.yaml"] = b"%YAML:1.0\n---\ncameras:\n" + b"- " * 40000 + b"x\n"
    return c


CORPORA = {
    "ply": ply_corpus,
    "obj": obj_corpus,
    "pc2": pc2_corpus,
    "c3d": c3d_corpus,
    "landmarks_json": landmarks_corpus,
    "feature_points_json": feature_points_corpus,
    "session_yaml": session_corpus,
    "rig_yaml": rig_corpus,
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(HERE, "corpus"))
    args = parser.parse_args()
    total = 0
    for target, make in CORPORA.items():
        folder = os.path.join(args.out, target)
        os.makedirs(folder, exist_ok=True)
        files = make()
        for name, data in sorted(files.items()):
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data)
            total += len(data)
        print(f"{target}: {len(files)} files, {sum(len(d) for d in files.values())} bytes")
    print(f"total: {total} bytes")


if __name__ == "__main__":
    main()
