// SPDX-License-Identifier: GPL-3.0-or-later
// Skeleton hints from a MeshLab picked-points file (.pp, saved by Edit > PickPoints).
#pragma once

#include <sdstylize/types.h>
#include <QString>

#include <map>
#include <string>

namespace sds::meshlab {

/// The active points of a .pp file by name: each names a template joint and pins it. Throws
/// sds::Error when the file cannot be read, is not a picked-points file, or a name repeats.
std::map<std::string, Eigen::Vector3d> read_picked_points(const QString& path);

}  // namespace sds::meshlab
