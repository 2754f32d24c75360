add_library(sdstylize_core STATIC
  src/bone_heat.cpp
  src/bvh.cpp
  src/embedding/block_figure.cpp
  src/embedding/distance_field.cpp
  src/embedding/embed_skeleton.cpp
  src/embedding/medial_graph.cpp
  src/embedding/orientation.cpp
  src/embedding/placement.cpp
  src/embedding/prepared_mesh.cpp
  src/embedding/search.cpp
  src/energy_solve.cpp
  src/energy_terms.cpp
  src/folds.cpp
  src/laplacian.cpp
  src/measure.cpp
  src/mesh_diagnosis.cpp
  src/parts.cpp
  src/rig.cpp
  src/skeleton.cpp
  src/sparse_cholesky.cpp
  src/stylizer.cpp
  src/subdivision.cpp
  src/target_skeleton.cpp
  src/weld.cpp)
target_include_directories(sdstylize_core PUBLIC include)
target_link_libraries(sdstylize_core
  PUBLIC Eigen3::Eigen
  PRIVATE SuiteSparse::CHOLMOD OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
target_compile_options(sdstylize_core PRIVATE ${SDSTYLIZE_WARNINGS})
