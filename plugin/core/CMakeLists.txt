add_library(sdstylize_core STATIC
  src/bone_heat.cpp
  src/bvh.cpp
  src/embedding.cpp
  src/embedding_field.cpp
  src/embedding_medial.cpp
  src/embedding_mesh.cpp
  src/embedding_orientation.cpp
  src/embedding_placement.cpp
  src/embedding_search.cpp
  src/energy_solve.cpp
  src/energy_terms.cpp
  src/laplacian.cpp
  src/measure.cpp
  src/mesh_diagnosis.cpp
  src/parts.cpp
  src/rig.cpp
  src/skeleton.cpp
  src/sparse_cholesky.cpp
  src/stylizer.cpp
  src/target_skeleton.cpp
  src/weld.cpp)
target_include_directories(sdstylize_core PUBLIC include)
target_link_libraries(sdstylize_core
  PUBLIC Eigen3::Eigen
  PRIVATE SuiteSparse::CHOLMOD OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
target_compile_options(sdstylize_core PRIVATE ${SDSTYLIZE_WARNINGS})
