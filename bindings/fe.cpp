// Bindings of dewing::fe (the structural model) and dewing::time (its integrator).
#include "array.h"

#include "dewing/common/error.h"
#include "dewing/fe/static_solver.h"
#include "dewing/fe/structural_model.h"
#include "dewing/fe/time_stepper.h"
#include "dewing/materials/gent.h"

namespace py = pybind11;
using namespace dewing;
using namespace dewing::fe;

void init_materials(py::module_& m) {
  m.attr("VACUUM_PERMITTIVITY") = kVacuumPermittivity;
  py::class_<GentMaterial>(m, "GentMaterial")
      .def(py::init<>())
      .def_readwrite("mu", &GentMaterial::mu)
      .def_readwrite("jm", &GentMaterial::jm)
      .def_readwrite("bulk", &GentMaterial::bulk)
      .def_readwrite("eps_r", &GentMaterial::eps_r)
      .def_readwrite("density", &GentMaterial::density)
      .def("permittivity", &GentMaterial::permittivity)
      .def("cauchy_stress", &GentMaterial::cauchy_stress, py::arg("F"), py::arg("E0"));
}

void init_fe(py::module_& m) {
  py::enum_<PrestretchMode>(m, "PrestretchMode")
      .value("equibiaxial", PrestretchMode::Equibiaxial)
      .value("chordwise", PrestretchMode::Chordwise);

  py::enum_<Supports>(m, "Supports")
      .value("lower_edge", Supports::LowerEdge)
      .value("end_faces", Supports::EndFaces);

  py::class_<MembraneParams>(m, "MembraneParams")
      .def(py::init<>())
      .def_readwrite("chord", &MembraneParams::chord)
      .def_readwrite("thickness", &MembraneParams::thickness)
      .def_readwrite("prestretch", &MembraneParams::prestretch)
      .def_readwrite("n_chord", &MembraneParams::n_chord)
      .def_readwrite("material", &MembraneParams::material)
      .def_readwrite("prestretch_mode", &MembraneParams::prestretch_mode)
      .def_readwrite("supports", &MembraneParams::supports)
      .def_readwrite("electrode", &MembraneParams::electrode)
      .def("spanwise_stretch", &MembraneParams::spanwise_stretch);

  py::class_<Actuation>(m, "Actuation")
      .def(py::init<>())
      .def_property(
          "upper_pressure", [](const Actuation& a) { return a.loads.upper_pressure; },
          [](Actuation& a, const SurfaceLoads::FaceValues& v) { a.loads.upper_pressure = v; })
      .def_property(
          "lower_pressure", [](const Actuation& a) { return a.loads.lower_pressure; },
          [](Actuation& a, const SurfaceLoads::FaceValues& v) { a.loads.lower_pressure = v; })
      .def_property(
          "upper_shear", [](const Actuation& a) { return a.loads.upper_shear; },
          [](Actuation& a, const SurfaceLoads::FaceValues& v) { a.loads.upper_shear = v; })
      .def_property(
          "lower_shear", [](const Actuation& a) { return a.loads.lower_shear; },
          [](Actuation& a, const SurfaceLoads::FaceValues& v) { a.loads.lower_shear = v; })
      .def_property(
          "nodal", [](const Actuation& a) { return a.loads.nodal; },
          [](Actuation& a, const VecX& v) { a.loads.nodal = v; })
      .def_readwrite("voltage", &Actuation::voltage)
      .def_readwrite("prestretch_fraction", &Actuation::prestretch_fraction)
      .def_readwrite("bulk_fraction", &Actuation::bulk_fraction);

  py::class_<StructuralModel>(m, "StructuralModel")
      .def(py::init<MembraneParams>(), py::arg("params"))
      .def_property_readonly("n_dofs", &StructuralModel::n_dofs)
      .def_property_readonly("n_free", &StructuralModel::n_free)
      .def_property_readonly("n_elements", &StructuralModel::n_elements)
      .def_property_readonly("free_dofs", &StructuralModel::free_dofs)
      .def_property_readonly("reference_coordinates", &StructuralModel::reference_coordinates)
      .def_property_readonly("force_scale", &StructuralModel::force_scale)
      .def("prestretched_guess", &StructuralModel::prestretched_guess)
      .def("expand", &StructuralModel::expand)
      .def("restrict_free", &StructuralModel::restrict_free)
      .def("mass", &StructuralModel::mass)
      .def("evaluate", &StructuralModel::evaluate, py::arg("u"), py::arg("actuation"),
           py::arg("tangent") = false, py::call_guard<py::gil_scoped_release>())
      .def("output", &StructuralModel::output, py::arg("u"), py::arg("voltage"))
      .def("mid_surface_y", &StructuralModel::mid_surface_y, py::arg("full"), py::arg("positions"))
      .def("fingerprint", &StructuralModel::fingerprint);

  py::class_<StructuralModel::Evaluation>(m, "Evaluation")
      .def_readonly("residual", &StructuralModel::Evaluation::residual)
      .def_readonly("tangent", &StructuralModel::Evaluation::tangent)
      .def_readonly("energy", &StructuralModel::Evaluation::energy)
      .def_readonly("external", &StructuralModel::Evaluation::external);

  py::class_<StructuralOutput>(m, "StructuralOutput")
      .def_readonly("x", &StructuralOutput::x)
      .def_readonly("position", &StructuralOutput::position)
      .def_readonly("camber", &StructuralOutput::camber)
      .def_readonly("tension", &StructuralOutput::tension)
      .def_readonly("tension_element", &StructuralOutput::tension_element)
      .def_readonly("thickness_element", &StructuralOutput::thickness_element)
      .def_readonly("pressure_element", &StructuralOutput::pressure_element);

  py::class_<NewtonOptions>(m, "NewtonOptions")
      .def(py::init<>())
      .def_readwrite("relative_tolerance", &NewtonOptions::relative_tolerance)
      .def_readwrite("max_iterations", &NewtonOptions::max_iterations)
      .def_readwrite("line_search", &NewtonOptions::line_search)
      .def_readwrite("max_load_steps", &NewtonOptions::max_load_steps)
      .def_readwrite("initial_increment", &NewtonOptions::initial_increment)
      .def_readwrite("check_stability", &NewtonOptions::check_stability)
      .def_readwrite("quick_iterations", &NewtonOptions::quick_iterations)
      .def_readwrite("soft_bulk_ratio", &NewtonOptions::soft_bulk_ratio)
      .def_readwrite("slack_tension", &NewtonOptions::slack_tension)
      .def_readwrite("voltage_tolerance", &NewtonOptions::voltage_tolerance);

  py::class_<StaticReport>(m, "StaticReport")
      .def_readonly("load_steps", &StaticReport::load_steps)
      .def_readonly("newton_iterations", &StaticReport::newton_iterations)
      .def_readonly("residual_norm", &StaticReport::residual_norm)
      .def_readonly("path", &StaticReport::path);

  m.def("negative_eigenvalue_count", &negative_eigenvalue_count, py::arg("tangent"),
        py::call_guard<py::gil_scoped_release>());

  py::class_<StaticSolver>(m, "StaticSolver")
      .def(py::init<const StructuralModel&, NewtonOptions>(), py::arg("model"), py::arg("options"),
           py::keep_alive<1, 2>())
      .def(
          "solve",
          [](const StaticSolver& s, const VecX& u, const Actuation& start,
             const Actuation& target) {
            StaticReport rep;
            VecX out;
            {
              py::gil_scoped_release release;
              out = s.solve(u, start, target, &rep);
            }
            return py::make_tuple(out, rep);
          },
          py::arg("u"), py::arg("start"), py::arg("target"));

  py::class_<time::GeneralizedAlphaOptions>(m, "GeneralizedAlphaOptions")
      .def(py::init<>())
      .def_readwrite("rho_inf", &time::GeneralizedAlphaOptions::rho_inf)
      .def_readwrite("relative_tolerance", &time::GeneralizedAlphaOptions::relative_tolerance)
      .def_readwrite("max_iterations", &time::GeneralizedAlphaOptions::max_iterations)
      .def_readwrite("reuse_tangent", &time::GeneralizedAlphaOptions::reuse_tangent)
      .def_readwrite("reuse_contraction", &time::GeneralizedAlphaOptions::reuse_contraction);

  py::class_<TimeStepper, time::Stepper>(m, "TimeStepper")
      .def(py::init<const StructuralModel&, const VecX&, const VecX&, const Actuation&,
                    time::GeneralizedAlphaOptions>(),
           py::arg("model"), py::arg("u"), py::arg("v"), py::arg("actuation"), py::arg("options"),
           py::keep_alive<1, 2>())
      .def("set_actuation", &TimeStepper::set_actuation, py::arg("actuation"))
      .def("reset_actuation", &TimeStepper::reset_actuation, py::arg("actuation"))
      .def("reset_state", &TimeStepper::reset_state, py::arg("u"), py::arg("actuation"))
      .def("set_reference_deflection", &TimeStepper::set_reference_deflection, py::arg("y"))
      .def_property("slack_tension", &TimeStepper::slack_tension, &TimeStepper::set_slack_tension)
      .def_property("max_substeps", &TimeStepper::max_substeps, &TimeStepper::set_max_substeps)
      .def_property_readonly("u", [](const TimeStepper& t) { return t.displacement(); })
      .def_property_readonly("v", [](const TimeStepper& t) { return t.state().v; })
      .def_property_readonly("a", [](const TimeStepper& t) { return t.state().a; })
      .def_property_readonly("actuation", [](const TimeStepper& t) { return t.actuation(); })
      .def_property_readonly("target", [](const TimeStepper& t) { return t.target(); })
      .def_property_readonly("alpha_m",
                             [](const TimeStepper& t) { return t.integrator().alpha_m(); })
      .def_property_readonly("alpha_f",
                             [](const TimeStepper& t) { return t.integrator().alpha_f(); });
}
