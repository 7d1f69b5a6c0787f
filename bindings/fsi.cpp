// Bindings of dewing::fsi (the coupled full-order model): conversion and forwarding only.
#include "array.h"

#include "dewing/fsi/coupled_model.h"

namespace py = pybind11;
using namespace dewing;
using namespace dewing::fsi;

void init_fsi(py::module_& m) {
  py::enum_<CouplingMethod>(m, "CouplingMethod")
      .value("fixed_point", CouplingMethod::FixedPoint)
      .value("aitken", CouplingMethod::Aitken)
      .value("iqn_ils", CouplingMethod::IqnIls);

  py::class_<CouplingOptions>(m, "CouplingOptions")
      .def(py::init<>())
      .def_readwrite("method", &CouplingOptions::method)
      .def_readwrite("tolerance", &CouplingOptions::tolerance)
      .def_readwrite("max_sub_iterations", &CouplingOptions::max_sub_iterations)
      .def_readwrite("relaxation", &CouplingOptions::relaxation)
      .def_readwrite("reuse_steps", &CouplingOptions::reuse_steps)
      .def_readwrite("warm_start", &CouplingOptions::warm_start)
      .def_readwrite("max_backtracks", &CouplingOptions::max_backtracks);

  py::class_<CouplingSide>(m, "CouplingSide")
      .def(py::init<>())
      .def_readwrite("fluid_group", &CouplingSide::fluid_group)
      .def_readwrite("structural_face", &CouplingSide::structural_face);

  py::class_<InterfaceMap>(m, "InterfaceMap")
      .def(py::init<int, double, const VecX&, std::vector<std::array<int, 2>>>(),
           py::arg("n_elements"), py::arg("station_spacing"), py::arg("node_x"), py::arg("faces"))
      .def("interpolate", &InterfaceMap::interpolate, py::arg("stations"))
      .def("distribute", &InterfaceMap::distribute, py::arg("face_forces"), py::arg("nodes"),
           py::arg("stations"));

  py::class_<CoupledModel, time::Stepper>(m, "CoupledModel")
      .def(py::init<const fe::StructuralModel&, fe::TimeStepper&, fv::FlowModel&, fv::FlowSolver&,
                    std::vector<CouplingSide>, std::vector<int>, CouplingOptions>(),
           py::arg("structural_model"), py::arg("structure"), py::arg("flow_model"),
           py::arg("flow"), py::arg("sides"), py::arg("fixed_groups"), py::arg("options"),
           py::keep_alive<1, 2>(), py::keep_alive<1, 3>(), py::keep_alive<1, 4>(),
           py::keep_alive<1, 5>())
      .def("place_mesh", &CoupledModel::place_mesh)
      .def("nodal_forces", &CoupledModel::nodal_forces)
      .def_property_readonly("interface", &CoupledModel::interface)
      .def_property_readonly("last_sub_iterations", &CoupledModel::last_sub_iterations)
      .def_property_readonly("last_residual", &CoupledModel::last_residual)
      .def("last_residual_history", &CoupledModel::last_residual_history);
}
