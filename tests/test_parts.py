"""Separate parts stay on the body: eyes in their sockets, a hat, hair cards floating a hair's
breadth off the head, a belt, a cape and a stick held in the hand, added as separate shells to
the procedural humanoid (whose joints are known exactly). Each keeps its gap to the body,
scaled with the figure (issue 9's "parts attached" check), and nothing folds."""

from __future__ import annotations

import numpy as np
import pymeshlab
import sdfilter
import sdstylize
from sdstylize import quality


def sphere(center, radius, rings=6, segments=10):
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    points = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    points = np.vstack([[0, 1, 0], points, [0, -1, 0]])
    faces = []
    last = len(points) - 1
    for s in range(segments):
        n = (s + 1) % segments
        faces.append([0, 1 + n, 1 + s])
        faces.append([last, 1 + (rings - 2) * segments + s, 1 + (rings - 2) * segments + n])
        for r in range(rings - 2):
            a, b = 1 + r * segments + s, 1 + r * segments + n
            faces += [[a, b, b + segments], [a, b + segments, a + segments]]
    return np.asarray(center) + radius * points, np.array(faces)


def tube(center, radius, length, axis=1, segments=10, closed=True):
    """A cylinder along `axis`, closed with fans at both ends (or open)."""
    angle = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.zeros((segments, 3))
    others = [a for a in range(3) if a != axis]
    ring[:, others[0]], ring[:, others[1]] = radius * np.cos(angle), radius * np.sin(angle)
    low, high = ring.copy(), ring.copy()
    low[:, axis], high[:, axis] = -length / 2, length / 2
    points = np.vstack([low, high])
    faces = []
    for s in range(segments):
        n = (s + 1) % segments
        faces += [[s, n, segments + n], [s, segments + n, segments + s]]
    if closed:
        ends = np.zeros((2, 3))
        ends[0, axis], ends[1, axis] = -length / 2, length / 2
        points = np.vstack([points, ends])
        for s in range(segments):
            n = (s + 1) % segments
            faces += [[2 * segments, n, s], [2 * segments + 1, segments + s, segments + n]]
    return np.asarray(center) + points, np.array(faces)


def torus(center, major, minor, rings=16, segments=6):
    u, v = np.meshgrid(
        np.linspace(0, 2 * np.pi, rings, endpoint=False),
        np.linspace(0, 2 * np.pi, segments, endpoint=False),
        indexing="ij",
    )
    x = (major + minor * np.cos(v)) * np.cos(u)
    z = (major + minor * np.cos(v)) * np.sin(u)
    y = minor * np.sin(v)
    points = np.stack([x, y, z], -1).reshape(-1, 3)
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, ((i + 1) % rings) * segments + j
            c, d = (
                ((i + 1) % rings) * segments + (j + 1) % segments,
                i * segments + (j + 1) % segments,
            )
            faces += [[a, d, c], [a, c, b]]
    return np.asarray(center) + points, np.array(faces)


def sheet(corner, right, down, columns=4, rows=6):
    """An open grid of quads split into triangles (a hair card, a cape)."""
    s, t = np.meshgrid(np.linspace(0, 1, columns + 1), np.linspace(0, 1, rows + 1), indexing="ij")
    points = np.asarray(corner) + s.reshape(-1, 1) * right + t.reshape(-1, 1) * down
    faces = []
    for i in range(columns):
        for j in range(rows):
            a, b = i * (rows + 1) + j, (i + 1) * (rows + 1) + j
            faces += [[a, b, b + 1], [a, b + 1, a + 1]]
    return points, np.array(faces)


def surface_z(vertices, y, x=0.0, front=True, band=0.02):
    near = (np.abs(vertices[:, 1] - y) < band) & (np.abs(vertices[:, 0] - x) < band)
    return vertices[near, 2].max() if front else vertices[near, 2].min()


def dressed_humanoid():
    """The procedural humanoid (faces +Z, Y up) with its accessories as separate parts."""
    character = sdfilter.procedural("humanoid_A")
    body, faces = sdfilter.arrays(character)
    j = character.joints
    head_y = 0.5 * (j["head"][1] + j["head_top"][1])
    front, back = surface_z(body, head_y), surface_z(body, head_y, front=False)
    top = body[:, 1].max()
    waist_y = j["pelvis"][1] + 0.06
    waist = np.abs(body[np.abs(body[:, 1] - waist_y) < 0.01][:, [0, 2]]).max()
    chest_back = surface_z(body, j["spine"][1], front=False)
    hand = j["r_hand"]
    parts = {
        "l_eye": sphere((0.035, head_y + 0.01, front - 0.008), 0.018),
        "r_eye": sphere((-0.035, head_y + 0.01, front - 0.008), 0.018),
        "hat": tube((0, top + 0.03, 0), 0.08, 0.07),
        "belt": torus((0, waist_y, 0), waist + 0.005, 0.012),
        "cape": sheet((-0.15, j["neck"][1], chest_back - 0.012), (0.3, 0, 0), (0, -0.45, -0.02)),
        "stick": tube((hand[0], hand[1], hand[2]), 0.012, 0.7),
    }
    for k, x in enumerate((-0.05, 0.0, 0.05)):
        parts[f"hair_{k}"] = sheet(
            (x - 0.02, head_y + 0.07, back - 0.004), (0.04, 0, 0), (0, -0.12, -0.01), 2, 4
        )
    vertices, all_faces = [body], [faces]
    offset = len(body)
    for points, part_faces in parts.values():
        vertices.append(points)
        all_faces.append(part_faces + offset)
        offset += len(points)
    return np.vstack(vertices), np.vstack(all_faces), character


def test_parts_stay_on_the_body_and_keep_their_gaps():
    vertices, faces, character = dressed_humanoid()
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertices, faces))
    report = sdfilter.apply(ms, skeleton_file=str(character.skeleton))
    after = ms.current_mesh().vertex_matrix()
    assert report["connected_components"] == 10
    # Eyes, hat, belt, cape and hair cards follow the surface under them; the stick holds the
    # hand bone (the fist closes around it) and follows its bones.
    assert report["attached_parts"] == 8
    up = np.array([0.0, 1.0, 0.0])
    drift, parts = quality.part_drift(vertices, after, faces.astype(np.int64), up)
    assert parts == 10
    assert drift <= 0.02, drift  # of the output height, as issue 9's check allows
    assert quality.inverted_faces(vertices, after, faces.astype(np.int64)) == 0
    assert report["inverted_faces"] == 0
