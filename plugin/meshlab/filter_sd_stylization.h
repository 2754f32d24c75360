// SPDX-License-Identifier: GPL-3.0-or-later
// MeshLab filter "SD Stylization": a thin adapter over the sdstylize core. Parameters in,
// selection to signature marks, mesh to matrices and back, errors to MLException.
#pragma once

#include <common/plugins/interfaces/filter_plugin.h>

#include <cstdint>
#include <memory>

namespace sds {
class Stylizer;
struct Embedding;
struct WeldedMesh;
}  // namespace sds

class FilterSDStylizationPlugin : public QObject, public FilterPlugin {
  Q_OBJECT
  MESHLAB_PLUGIN_IID_EXPORTER(FILTER_PLUGIN_IID)
  Q_INTERFACES(FilterPlugin)

 public:
  enum { FP_SD_STYLIZATION };

  FilterSDStylizationPlugin();
  ~FilterSDStylizationPlugin() override;

  QString pluginName() const override;
  QString vendor() const override;
  QString filterName(ActionIDType filter) const override;
  QString pythonFilterName(ActionIDType filter) const override;
  QString filterInfo(ActionIDType filter) const override;
  FilterClass getClass(const QAction* a) const override;
  FilterArity filterArity(const QAction*) const override;
  int getPreConditions(const QAction*) const override;
  int postCondition(const QAction*) const override;
  RichParameterList initParameterList(const QAction*, const MeshModel& m) override;
  std::map<std::string, QVariant> applyFilter(const QAction* action,
                                              const RichParameterList& parameters, MeshDocument& md,
                                              unsigned int& postConditionMask,
                                              vcg::CallBackPos* cb) override;

 private:
  std::map<std::string, QVariant> stylize(const RichParameterList& parameters, MeshDocument& md,
                                          vcg::CallBackPos* cb);

  // The last setup, kept so that a preview or a re-run that changes only the proportions or the
  // emphasis factors re-solves in milliseconds instead of binding and factoring again.
  uint64_t cached_setup_ = 0;
  std::shared_ptr<const sds::Stylizer> cached_stylizer_;
  std::shared_ptr<const sds::Embedding> cached_embedding_;  // when the skeleton was embedded
  std::shared_ptr<const sds::WeldedMesh> cached_weld_;      // the mesh the Stylizer works on
};
