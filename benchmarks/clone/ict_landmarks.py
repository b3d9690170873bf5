#!/usr/bin/env python3
"""Writes exclone landmark files (JSON) for the ICT-FaceKit cloning cases.

The landmarks are the 68 Multi-PIE vertices of ICT's regions_and_landmarks.txt
(named mp68_00 .. mp68_67, dlib order) plus the two mouth corners
(mouth_corner_right = 6648, mouth_corner_left = 6684).

  ict_landmarks.py REGIONS OUT.json                  # as vertex ids (ICT topology)
  ict_landmarks.py REGIONS OUT.json --positions-from MESH.obj
      # as positions read at the same ICT vertex ids of an ICT-topology mesh
      # (identity_sample.obj, identity_affine.obj) for a remeshed target; they
      # are snapped onto the target surface when read.
"""
import argparse
import json


def read_regions(path):
    ids, corners = [], {}
    for line in open(path):
        if line.startswith("landmarks_multipie68"):
            ids = [int(x) for x in line.split()[1:]]
        elif line.startswith("mouth_corner_right_subject"):
            corners["mouth_corner_right"] = int(line.split()[1])
        elif line.startswith("mouth_corner_left_subject"):
            corners["mouth_corner_left"] = int(line.split()[1])
    assert len(ids) == 68 and len(corners) == 2, "unexpected regions file"
    return ids, corners


def read_obj_vertices(path):
    v = []
    for line in open(path):
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("regions")
    ap.add_argument("out")
    ap.add_argument("--positions-from")
    a = ap.parse_args()
    ids, corners = read_regions(a.regions)
    named = [("mp68_%02d" % i, v) for i, v in enumerate(ids)]
    named += sorted(corners.items())
    pos = read_obj_vertices(a.positions_from) if a.positions_from else None
    out = []
    for name, v in named:
        if pos is None:
            out.append({"name": name, "vertex": v})
        else:
            out.append({"name": name, "position": pos[v], "ict_vertex": v})
    with open(a.out, "w") as f:
        json.dump({"landmarks": out}, f, indent=1)


if __name__ == "__main__":
    main()
