# The C++ library: one static library, namespace dewing, one folder per concept.
add_library(dewing STATIC
  dewing/common/direct_solver.cpp
  dewing/materials/gent.cpp
  dewing/fe/hex8.cpp
  dewing/fe/structural_model.cpp
  dewing/fe/static_solver.cpp
  dewing/fe/time_stepper.cpp
  dewing/time/generalized_alpha.cpp
  dewing/time/checkpoint.cpp
  dewing/time/run.cpp
  dewing/time/first_order.cpp
  dewing/rom/linear_system.cpp
  dewing/control/state_space_controller.cpp
  dewing/fv/mesh.cpp
  dewing/fv/flux.cpp
  dewing/fv/flow_model.cpp
  dewing/fv/flow_solver.cpp
  dewing/fv/linear_solver.cpp
  dewing/fsi/interface.cpp
  dewing/fsi/mesh_motion.cpp
  dewing/fsi/coupled_model.cpp
)
target_include_directories(dewing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dewing
  PUBLIC Eigen3::Eigen SUNDIALS::nvecserial_shared SUNDIALS::sunlinsolband_shared
         SUNDIALS::sunmatrixband_shared SUNDIALS::cvode_shared SUNDIALS::sunlinsoldense_shared
         SUNDIALS::sunmatrixdense_shared
  PRIVATE dewing_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(dewing PUBLIC OpenMP::OpenMP_CXX)
endif()
