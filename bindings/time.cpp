// Bindings of dewing::time: the stepping protocol, checkpoints and the run loop.
#include "array.h"

#include "dewing/common/error.h"
#include "dewing/time/first_order.h"
#include "dewing/time/run.h"

namespace py = pybind11;
using namespace dewing;
using namespace dewing::time;

namespace {
// Python subclasses of Observer and Controller: called from the run loop, which runs without
// the GIL, so each override takes it first.
class PyObserver : public Observer {
public:
  using Observer::Observer;
  void start(Stepper& s) override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE(void, Observer, start, s);
  }
  void before_step(Stepper& s, long k, double t_next) override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE(void, Observer, before_step, s, k, t_next);
  }
  void after_step(Stepper& s, long k, const StepReport& r) override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE(void, Observer, after_step, s, k, r);
  }
  void finish(Stepper& s) override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE(void, Observer, finish, s);
  }
};

class PyController : public Controller {
public:
  using Controller::Controller;
  int n_measurements() const override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE_PURE(int, Controller, n_measurements);
  }
  int n_commands() const override {
    py::gil_scoped_acquire gil;
    PYBIND11_OVERRIDE_PURE(int, Controller, n_commands);
  }
  void update(double t, const VecX& y, VecX& u) override {
    py::gil_scoped_acquire gil;
    py::function f = py::get_override(static_cast<const Controller*>(this), "update");
    if (!f) throw Error("controller: update() is not implemented");
    u = f(t, y).cast<VecX>();
  }
};
}  // namespace

void init_time(py::module_& m) {
  py::class_<StepReport>(m, "StepReport")
      .def(py::init<>())
      .def_readonly("iterations", &StepReport::iterations)
      .def_readonly("linear_iterations", &StepReport::linear_iterations)
      .def_readonly("factorizations", &StepReport::factorizations)
      .def_readonly("initial_residual", &StepReport::initial_residual)
      .def_readonly("residual_norm", &StepReport::residual_norm)
      .def_readonly("update_norm", &StepReport::update_norm)
      .def_readonly("converged", &StepReport::converged)
      .def_readonly("substeps", &StepReport::substeps)
      .def_readonly("halvings", &StepReport::halvings)
      .def_readonly("history", &StepReport::history)
      .def_readonly("update_history", &StepReport::update_history)
      .def_readonly("refactored", &StepReport::refactored)
      .def_readonly("seconds_residual", &StepReport::seconds_residual)
      .def_readonly("seconds_jacobian", &StepReport::seconds_jacobian)
      .def_readonly("seconds_factorization", &StepReport::seconds_factorization)
      .def_readonly("seconds_krylov", &StepReport::seconds_krylov);

  py::class_<Snapshot>(m, "Snapshot");

  py::class_<Checkpoint>(m, "Checkpoint")
      .def(py::init<>())
      .def_readwrite("arrays", &Checkpoint::arrays)
      .def_readwrite("strings", &Checkpoint::strings);
  m.def("write_checkpoint", &write_checkpoint, py::arg("path"), py::arg("checkpoint"),
        py::call_guard<py::gil_scoped_release>());
  m.def("read_checkpoint", &read_checkpoint, py::arg("path"),
        py::call_guard<py::gil_scoped_release>());

  py::class_<OutputField>(m, "OutputField")
      .def_readonly("name", &OutputField::name)
      .def_readonly("size", &OutputField::size);

  py::class_<Stepper>(m, "Stepper")
      .def_property_readonly("time", &Stepper::time)
      .def("step", &Stepper::step, py::arg("dt"), py::call_guard<py::gil_scoped_release>())
      .def("save", &Stepper::save)
      .def("restore", &Stepper::restore, py::arg("snapshot"))
      .def("checkpoint", &Stepper::checkpoint)
      .def("load_checkpoint", &Stepper::load_checkpoint, py::arg("checkpoint"))
      .def("fingerprint", &Stepper::fingerprint)
      .def("input_names", &Stepper::input_names)
      .def("set_input", &Stepper::set_input, py::arg("channel"), py::arg("value"))
      .def("input", &Stepper::input, py::arg("channel"))
      .def("output_fields", &Stepper::output_fields)
      .def("outputs",
           [](const Stepper& s) {
             VecX y;
             s.outputs(y);
             return y;
           })
      .def("input_index", &Stepper::input_index, py::arg("name"))
      .def("output_index", &Stepper::output_index, py::arg("name"))
      .def("output_size", &Stepper::output_size);

  py::class_<Signal>(m, "Signal")
      .def(py::init<double>(), py::arg("constant"))
      .def(py::init<VecX, VecX>(), py::arg("times"), py::arg("values"))
      .def("__call__", &Signal::operator(), py::arg("t"));

  py::class_<Observer, PyObserver>(m, "Observer")
      .def(py::init<>())
      .def("start", &Observer::start)
      .def("before_step", &Observer::before_step)
      .def("after_step", &Observer::after_step)
      .def("finish", &Observer::finish);

  py::class_<Controller, PyController>(m, "Controller").def(py::init<>());

  py::class_<SignalInput, Observer>(m, "SignalInput")
      .def(py::init<int, Signal>(), py::arg("channel"), py::arg("signal"));

  py::class_<ControllerHook, Observer>(m, "ControllerHook")
      .def(py::init<Controller&, std::vector<int>, std::vector<int>>(), py::arg("controller"),
           py::arg("measured"), py::arg("commanded"), py::keep_alive<1, 2>());

  py::class_<Recorder, Observer>(m, "Recorder")
      .def(py::init<double>(), py::arg("interval"))
      .def("time", &Recorder::time)
      .def("outputs", &Recorder::outputs)
      .def("inputs", &Recorder::inputs)
      .def("iterations", &Recorder::iterations)
      .def("linear_iterations", &Recorder::linear_iterations)
      .def_property_readonly("samples", &Recorder::samples);

  py::class_<Progress, Observer>(m, "Progress")
      .def(py::init<Progress::Callback, double>(), py::arg("callback"), py::arg("seconds"));

  py::class_<CheckpointWriter>(m, "CheckpointWriter")
      .def(py::init<std::string, long, std::map<std::string, std::string>>(), py::arg("path"),
           py::arg("every"), py::arg("metadata") = std::map<std::string, std::string>{});

  py::class_<RunReport>(m, "RunReport")
      .def_readonly("steps", &RunReport::steps)
      .def_readonly("first_step", &RunReport::first_step)
      .def_readonly("resumed", &RunReport::resumed)
      .def_readonly("seconds", &RunReport::seconds)
      .def_readonly("halved_steps", &RunReport::halved_steps);

  py::class_<FirstOrderSystem>(m, "FirstOrderSystem")
      .def("size", &FirstOrderSystem::size)
      .def("input_names", &FirstOrderSystem::input_names)
      .def("fingerprint", &FirstOrderSystem::fingerprint);

  py::class_<CvodeOptions>(m, "CvodeOptions")
      .def(py::init<>())
      .def_readwrite("stiff", &CvodeOptions::stiff)
      .def_readwrite("relative_tolerance", &CvodeOptions::relative_tolerance)
      .def_readwrite("absolute_tolerance", &CvodeOptions::absolute_tolerance)
      .def_readwrite("max_internal_steps", &CvodeOptions::max_internal_steps);

  py::class_<CvodeStepper, Stepper>(m, "CvodeStepper")
      .def(py::init<const FirstOrderSystem&, const VecX&, double, CvodeOptions>(),
           py::arg("system"), py::arg("x0"), py::arg("t0"), py::arg("options"),
           py::keep_alive<1, 2>())
      .def("set_input_limits", &CvodeStepper::set_input_limits, py::arg("channel"),
           py::arg("lower"), py::arg("upper"))
      .def_property_readonly("state", &CvodeStepper::state)
      .def_property_readonly("saturated_steps", &CvodeStepper::saturated_steps);

  m.def("steps_to_reach", &steps_to_reach, py::arg("t0"), py::arg("t_end"), py::arg("dt"));
  m.def("run", &run, py::arg("stepper"), py::arg("t_end"), py::arg("dt"), py::arg("observers"),
        py::arg("checkpoint") = nullptr, py::arg("max_halvings") = 0,
        py::call_guard<py::gil_scoped_release>());
}
