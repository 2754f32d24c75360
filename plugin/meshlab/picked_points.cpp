// SPDX-License-Identifier: GPL-3.0-or-later
#include "picked_points.h"

#include <QDomDocument>
#include <QFile>

namespace sds::meshlab {

std::map<std::string, Eigen::Vector3d> read_picked_points(const QString& path) {
  const std::string where = "the skeleton hints file \"" + path.toStdString() + "\"";
  QFile file(path);
  if (!file.open(QIODevice::ReadOnly)) throw Error("cannot read " + where);
  QDomDocument doc;
  QString problem;
  int line = 0;
  if (!doc.setContent(&file, &problem, &line))
    throw Error(where + " is not XML (line " + std::to_string(line) + ": " + problem.toStdString() +
                ")");
  if (doc.documentElement().tagName() != "PickedPoints")
    throw Error(where + " is not a MeshLab picked-points (.pp) file");
  std::map<std::string, Eigen::Vector3d> points;
  for (QDomElement p = doc.documentElement().firstChildElement("point"); !p.isNull();
       p = p.nextSiblingElement("point")) {
    if (p.attribute("active", "1") == "0") continue;
    const std::string name = p.attribute("name").trimmed().toStdString();
    bool ok[3];
    const Eigen::Vector3d at(p.attribute("x").toDouble(&ok[0]), p.attribute("y").toDouble(&ok[1]),
                             p.attribute("z").toDouble(&ok[2]));
    if (!ok[0] || !ok[1] || !ok[2] || !at.allFinite())
      throw Error(where + ": point \"" + name + "\" has no valid x, y, z");
    if (!points.emplace(name, at).second)
      throw Error(where + ": two active points are named \"" + name + "\"");
  }
  return points;
}

}  // namespace sds::meshlab
