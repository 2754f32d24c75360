// SPDX-License-Identifier: GPL-3.0-or-later
// Midpoint subdivision: a finer sampling of the same surface.
#pragma once

#include "sdstylize/types.h"

namespace sds {

/// Splits every face into four at its edges' midpoints, `levels` times: the surface is
/// unchanged (no smoothing), the input's vertices come first in the same order, each edge's
/// midpoint is shared by the faces on both sides, and every face keeps its winding.
void midpoint_subdivision(const Vertices& V, const Faces& F, int levels, Vertices& V_out,
                          Faces& F_out);

}  // namespace sds
