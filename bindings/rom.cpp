// Bindings of dewing::rom (reduced-order models as steppers of the time layer).
#include "array.h"

#include "dewing/rom/linear_system.h"

namespace py = pybind11;
using namespace dewing;
using dewing::rom::BilinearSystem;
using dewing::rom::LinearSystem;

void init_rom(py::module_& m) {
  py::class_<LinearSystem, time::Stepper>(m, "LinearSystem")
      .def(py::init<MatX, MatX, MatX, MatX, std::vector<std::string>, std::vector<std::string>,
                    std::vector<int>, VecX, VecX, double>(),
           py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::arg("input_names"),
           py::arg("output_names"), py::arg("output_sizes"), py::arg("input_min"),
           py::arg("input_max"), py::arg("dt"))
      .def_property_readonly("n_states", &LinearSystem::n_states)
      .def_property_readonly("n_inputs", &LinearSystem::n_inputs)
      .def_property_readonly("n_outputs", &LinearSystem::n_outputs)
      .def_property_readonly("is_discrete", &LinearSystem::is_discrete)
      .def_property_readonly("dt", &LinearSystem::dt)
      .def_property_readonly("A", &LinearSystem::A)
      .def_property_readonly("B", &LinearSystem::B)
      .def_property_readonly("C", &LinearSystem::C)
      .def_property_readonly("D", &LinearSystem::D)
      .def_property_readonly("input_min", &LinearSystem::input_min)
      .def_property_readonly("input_max", &LinearSystem::input_max)
      .def_property_readonly("state", &LinearSystem::state)
      .def("set_state", &LinearSystem::set_state, py::arg("x"))
      .def("set_time", &LinearSystem::set_time, py::arg("t"))
      .def_property_readonly("applied_inputs", &LinearSystem::applied_inputs)
      .def_property_readonly("requested_inputs", &LinearSystem::requested_inputs)
      .def("saturated", &LinearSystem::saturated, py::arg("channel"))
      .def("transition", &LinearSystem::transition, py::arg("dt"));

  py::class_<BilinearSystem, LinearSystem>(m, "BilinearSystem")
      .def(py::init<MatX, MatX, MatX, MatX, std::vector<std::string>, std::vector<std::string>,
                    std::vector<int>, VecX, VecX, double, std::vector<MatX>>(),
           py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::arg("input_names"),
           py::arg("output_names"), py::arg("output_sizes"), py::arg("input_min"),
           py::arg("input_max"), py::arg("dt"), py::arg("N"))
      .def_property_readonly("N", &BilinearSystem::N);
}
