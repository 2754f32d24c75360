// SPDX-License-Identifier: GPL-3.0-or-later
// A small reader of triangle meshes for the evaluation tools: OFF, OBJ and PLY (ASCII or binary
// little-endian, any scalar types). Polygons are split into fans of triangles.
#pragma once

#include "sdstylize/types.h"

#include <string>

namespace sds::tools {

/// Reads the mesh at `path`, choosing the format by the extension (.off, .obj, .ply). Throws
/// Error naming the file and the problem.
void read_mesh(const std::string& path, Vertices* V, Faces* F);

}  // namespace sds::tools
