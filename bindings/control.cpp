// Bindings of dewing::control (the discrete controllers of the run loop's controller hook).
// Thin: python/dewing/control builds the laws, validates and documents.
#include "array.h"

#include "dewing/control/state_space_controller.h"

namespace py = pybind11;
using namespace dewing;
using dewing::control::StateSpaceController;
using dewing::control::StateSpaceLaw;

void init_control(py::module_& m) {
  py::class_<StateSpaceLaw>(m, "StateSpaceLaw")
      .def(py::init<>())
      .def_readwrite("A", &StateSpaceLaw::A)
      .def_readwrite("B", &StateSpaceLaw::B)
      .def_readwrite("C", &StateSpaceLaw::C)
      .def_readwrite("D", &StateSpaceLaw::D)
      .def_readwrite("B_aw", &StateSpaceLaw::B_aw)
      .def_readwrite("w_op", &StateSpaceLaw::w_op)
      .def_readwrite("u_op", &StateSpaceLaw::u_op)
      .def_readwrite("u_min", &StateSpaceLaw::u_min)
      .def_readwrite("u_max", &StateSpaceLaw::u_max)
      .def_readwrite("x0", &StateSpaceLaw::x0)
      .def_readwrite("sample_time", &StateSpaceLaw::sample_time)
      .def_readwrite("square_root_commands", &StateSpaceLaw::square_root_commands);

  // A time::Controller: the run loop's ControllerHook (_core.time) takes it.
  py::class_<StateSpaceController, time::Controller>(m, "StateSpaceController")
      .def(py::init<StateSpaceLaw, int, std::vector<time::Signal>>(), py::arg("law"),
           py::arg("n_measurements"), py::arg("references"))
      .def(
          "update",
          [](StateSpaceController& c, double t, const VecX& y) {
            VecX u;
            c.update(t, y, u);
            return u;
          },
          py::arg("t"), py::arg("y"))
      .def("reset", &StateSpaceController::reset)
      .def_property_readonly("n_measurements", &StateSpaceController::n_measurements)
      .def_property_readonly("n_commands", &StateSpaceController::n_commands)
      .def_property_readonly("n_states", &StateSpaceController::n_states)
      .def_property_readonly("n_references", &StateSpaceController::n_references)
      .def_property_readonly("state", &StateSpaceController::state)
      .def_property_readonly("unsaturated_command", &StateSpaceController::unsaturated_command)
      .def_property_readonly("law_input", &StateSpaceController::law_input)
      .def_property_readonly("updates", &StateSpaceController::updates)
      .def_property_readonly("saturated_updates", &StateSpaceController::saturated_updates)
      .def_property_readonly("law", &StateSpaceController::law)
      .def_property_readonly("fingerprint", &StateSpaceController::fingerprint);
}
