// Bindings of dewing::fv (the finite-volume flow solver): conversion and forwarding only;
// defaults, validation messages and documentation for users live in python/dewing/fv.py.
// States cross as (n_cells, 4) float64 arrays (copied, see array.h).
#include "array.h"

#include "dewing/common/error.h"
#include "dewing/fv/flow_solver.h"

namespace py = pybind11;
using namespace dewing;
using namespace dewing::fv;

void init_fv(py::module_& m) {
  py::class_<Mesh>(m, "Mesh")
      .def(py::init([](const Eigen::MatrixX2d& nodes, std::vector<std::vector<int>> cells,
                       const std::vector<std::array<int, 2>>& edges, const std::vector<int>& group,
                       std::vector<std::string> names, double max_skewness) {
             QualityLimits q;
             q.max_skewness = max_skewness;
             return Mesh(nodes, std::move(cells), edges, group, std::move(names), q);
           }),
           py::arg("nodes"), py::arg("cells"), py::arg("boundary_edges"),
           py::arg("boundary_edge_group"), py::arg("group_names"), py::arg("max_skewness"))
      .def("group_index", &Mesh::group_index, py::arg("name"))
      .def("face_nodes",
           [](const Mesh& me, const std::vector<int>& faces) {
             std::vector<std::array<int, 2>> out;
             for (int f : faces) out.push_back({me.faces().at(f).n0, me.faces().at(f).n1});
             return out;
           })
      .def_property_readonly("n_cells", &Mesh::n_cells)
      .def_property_readonly("n_nodes", &Mesh::n_nodes)
      .def_property_readonly("n_faces", &Mesh::n_faces)
      .def_property_readonly("nodes", &Mesh::nodes)
      .def_property_readonly("cells", &Mesh::cells)
      .def_property_readonly("group_names", &Mesh::group_names)
      .def("group_faces", &Mesh::group_faces, py::arg("group"))
      .def_property_readonly("volumes", &Mesh::volumes)
      .def_property_readonly("skewness", &Mesh::skewness)
      .def_property_readonly("centroids",
                             [](const Mesh& me) {
                               Eigen::MatrixX2d c(me.n_cells(), 2);
                               for (int i = 0; i < me.n_cells(); ++i)
                                 c.row(i) = me.centroids()[i].transpose();
                               return c;
                             })
      .def("face_geometry", [](const Mesh& me, const std::vector<int>& faces) {
        // rows: centre x, centre y, normal x, normal y, length
        Eigen::MatrixXd g(faces.size(), 5);
        for (size_t k = 0; k < faces.size(); ++k) {
          const Face& f = me.faces().at(faces[k]);
          g.row(k) << f.centre(0), f.centre(1), f.normal(0), f.normal(1), f.area;
        }
        return g;
      });

  py::class_<GasModel>(m, "GasModel")
      .def(py::init<>())
      .def_readwrite("gas_constant", &GasModel::gas_constant)
      .def_readwrite("gamma", &GasModel::gamma)
      .def_readwrite("prandtl", &GasModel::prandtl)
      .def_readwrite("viscosity", &GasModel::viscosity)
      .def_readwrite("reference_pressure", &GasModel::reference_pressure)
      .def("cp", &GasModel::cp)
      .def("conservative", &GasModel::conservative, py::arg("w"))
      .def("sound_speed", &GasModel::sound_speed, py::arg("temperature"))
      .def("temperature_of_sound_speed", &GasModel::temperature_of_sound_speed, py::arg("a"))
      .def("pressure_of", &GasModel::pressure_of, py::arg("density"), py::arg("temperature"));

  py::enum_<BoundaryKind>(m, "BoundaryKind")
      .value("wall", BoundaryKind::Wall)
      .value("velocity_inlet", BoundaryKind::VelocityInlet)
      .value("pressure_outlet", BoundaryKind::PressureOutlet)
      .value("far_field", BoundaryKind::FarField)
      .value("free_stream", BoundaryKind::FreeStream)
      .value("symmetry", BoundaryKind::Symmetry)
      .value("dirichlet", BoundaryKind::Dirichlet);

  py::class_<BoundaryCondition>(m, "BoundaryCondition")
      .def(py::init([](BoundaryKind k, const State& d) {
             return BoundaryCondition{k, d};
           }),
           py::arg("kind"), py::arg("data"))
      .def_readwrite("kind", &BoundaryCondition::kind)
      .def_readwrite("data", &BoundaryCondition::data);

  py::class_<AusmParams>(m, "AusmParams")
      .def(py::init<>())
      .def_readwrite("cutoff_mach", &AusmParams::cutoff_mach)
      .def_readwrite("kp", &AusmParams::kp)
      .def_readwrite("ku", &AusmParams::ku)
      .def_readwrite("sigma", &AusmParams::sigma);

  py::class_<FlowOptions>(m, "FlowOptions")
      .def(py::init<>())
      .def_readwrite("second_order", &FlowOptions::second_order)
      .def_readwrite("limiter", &FlowOptions::limiter)
      .def_readwrite("limiter_k", &FlowOptions::limiter_k)
      .def_readwrite("ausm", &FlowOptions::ausm)
      .def_readwrite("reference_velocity", &FlowOptions::reference_velocity)
      .def_readwrite("reference_length", &FlowOptions::reference_length)
      .def_readwrite("reference_density", &FlowOptions::reference_density)
      .def_readwrite("far_field_speed_ratio", &FlowOptions::far_field_speed_ratio)
      .def_readwrite("analytic_jacobian", &FlowOptions::analytic_jacobian)
      .def_readwrite("float_jacobian_aspect", &FlowOptions::float_jacobian_aspect);

  py::class_<WallLoads>(m, "WallLoads")
      .def_readonly("pressure_force", &WallLoads::pressure_force)
      .def_readonly("viscous_force", &WallLoads::viscous_force)
      .def_readonly("moment", &WallLoads::moment);

  py::class_<FlowModel>(m, "FlowModel")
      .def(py::init([](const Mesh& mesh, const GasModel& gas, std::vector<BoundaryCondition> b,
                       const FlowOptions& o) { return new FlowModel(mesh, gas, std::move(b), o); }),
           py::arg("mesh"), py::arg("gas"), py::arg("boundaries"), py::arg("options"))
      .def_property_readonly("mesh", &FlowModel::mesh, py::return_value_policy::reference_internal)
      .def("set_boundary_data", py::overload_cast<int, const State&>(&FlowModel::set_boundary_data),
           py::arg("group"), py::arg("data"))
      .def("boundary_data", py::overload_cast<int>(&FlowModel::boundary_data, py::const_),
           py::arg("group"))
      .def("set_source", &FlowModel::set_source, py::arg("source"))
      .def_property_readonly("grid_flux", &FlowModel::grid_flux)
      .def("residual",
           [](const FlowModel& fm, const State& w) {
             State r;
             fm.residual(w, r);
             return r;
           })
      .def("residual_norms", &FlowModel::residual_norms)
      .def("derived_fields",
           [](const FlowModel& fm, const State& w) {
             VecX rho, mach;
             fm.derived_fields(w, rho, mach);
             return py::make_tuple(rho, mach);
           })
      .def("jacobian",
           [](const FlowModel& fm, const State& w) {
             SpMat j = fm.jacobian_pattern();
             fm.jacobian(w, j);
             return j;
           })
      .def("wall_distribution",
           [](const FlowModel& fm, const State& w, int group, double p_inf) {
             VecX p;
             Eigen::MatrixX2d t;
             fm.wall_distribution(w, group, p_inf, p, t);
             return py::make_tuple(p, t);
           })
      .def("wall_loads", &FlowModel::wall_loads);

  py::class_<PseudoTimeOptions>(m, "PseudoTimeOptions")
      .def(py::init<>())
      .def_readwrite("cfl_initial", &PseudoTimeOptions::cfl_initial)
      .def_readwrite("cfl_max", &PseudoTimeOptions::cfl_max)
      .def_readwrite("cfl_growth", &PseudoTimeOptions::cfl_growth)
      .def_readwrite("max_iterations", &PseudoTimeOptions::max_iterations)
      .def_readwrite("relative_tolerance", &PseudoTimeOptions::relative_tolerance)
      .def_readwrite("absolute_tolerance", &PseudoTimeOptions::absolute_tolerance)
      .def_readwrite("direct_solver", &PseudoTimeOptions::direct_solver)
      .def_readwrite("update_tolerance", &PseudoTimeOptions::update_tolerance)
      .def_readwrite("update_max_norm", &PseudoTimeOptions::update_max_norm)
      .def_readwrite("scaled_linear_residual", &PseudoTimeOptions::scaled_linear_residual)
      .def_readwrite("extrapolate", &PseudoTimeOptions::extrapolate)
      .def_readwrite("jacobian_free", &PseudoTimeOptions::jacobian_free)
      .def_readwrite("linearized_product", &PseudoTimeOptions::linearized_product)
      .def_readwrite("reuse_preconditioner", &PseudoTimeOptions::reuse_preconditioner)
      .def_readwrite("preconditioner_steps", &PseudoTimeOptions::preconditioner_steps)
      .def_readwrite("gmres", &PseudoTimeOptions::gmres)
      .def_readwrite("multigrid", &PseudoTimeOptions::multigrid);

  py::class_<GmresOptions>(m, "GmresOptions")
      .def(py::init<>())
      .def_readwrite("relative_tolerance", &GmresOptions::relative_tolerance)
      .def_readwrite("restart", &GmresOptions::restart)
      .def_readwrite("max_iterations", &GmresOptions::max_iterations);

  py::class_<MultigridOptions>(m, "MultigridOptions")
      .def(py::init<>())
      .def_readwrite("levels", &MultigridOptions::levels)
      .def_readwrite("coarsest_rows", &MultigridOptions::coarsest_rows)
      .def_readwrite("pre_smoothing", &MultigridOptions::pre_smoothing)
      .def_readwrite("smoother_partitions", &MultigridOptions::smoother_partitions)
      .def_readwrite("partition_window", &MultigridOptions::partition_window)
      .def_readwrite("cycle", &MultigridOptions::cycle)
      .def_readwrite("strength", &MultigridOptions::strength)
      .def_readwrite("coarse_strength", &MultigridOptions::coarse_strength)
      .def_readwrite("fused_smoothing", &MultigridOptions::fused_smoothing);

  py::class_<SolveReport>(m, "SolveReport")
      .def_readonly("iterations", &SolveReport::iterations)
      .def_readonly("linear_iterations", &SolveReport::linear_iterations)
      .def_readonly("initial_residual", &SolveReport::initial_residual)
      .def_readonly("final_residual", &SolveReport::final_residual)
      .def_readonly("final_update", &SolveReport::final_update)
      .def_readonly("converged", &SolveReport::converged)
      .def_readonly("history", &SolveReport::history)
      .def_readonly("update_history", &SolveReport::update_history)
      .def_readonly("cfl_history", &SolveReport::cfl_history)
      .def_readonly("linear_history", &SolveReport::linear_history)
      .def_readonly("linear_residual_history", &SolveReport::linear_residual_history)
      .def_readonly("rejected", &SolveReport::rejected)
      .def_readonly("final_update_cell", &SolveReport::final_update_cell)
      .def_readonly("final_update_variable", &SolveReport::final_update_variable)
      .def_readonly("seconds_residual", &SolveReport::seconds_residual)
      .def_readonly("seconds_jacobian", &SolveReport::seconds_jacobian)
      .def_readonly("seconds_factorization", &SolveReport::seconds_factorization)
      .def_readonly("seconds_krylov", &SolveReport::seconds_krylov);

  py::class_<GustField>(m, "GustField")
      .def(py::init<>())
      .def_readwrite("enabled", &GustField::enabled)
      .def_readwrite("entry", &GustField::entry);

  py::class_<FreeStream>(m, "FreeStream")
      .def(py::init<>())
      .def_readwrite("speed", &FreeStream::speed)
      .def_readwrite("alpha_deg", &FreeStream::alpha_deg)
      .def_readwrite("temperature", &FreeStream::temperature);

  py::class_<LoadReference>(m, "LoadReference")
      .def(py::init<>())
      .def_readwrite("groups", &LoadReference::groups)
      .def_readwrite("point", &LoadReference::point)
      .def_readwrite("dynamic_pressure", &LoadReference::dynamic_pressure)
      .def_readwrite("chord", &LoadReference::chord);

  py::class_<Coefficients>(m, "Coefficients")
      .def_readonly("cl", &Coefficients::cl)
      .def_readonly("cd", &Coefficients::cd)
      .def_readonly("cm", &Coefficients::cm)
      .def_readonly("cd_pressure", &Coefficients::cd_pressure);

  py::class_<FlowSolver, time::Stepper>(m, "FlowSolver")
      .def(py::init<FlowModel&, const State&, double>(), py::arg("model"), py::arg("initial"),
           py::arg("temperature_ref"), py::keep_alive<1, 2>())
      .def("solve_steady", &FlowSolver::solve_steady, py::arg("options"),
           py::arg("require_convergence") = true, py::call_guard<py::gil_scoped_release>())
      .def("set_step_options", &FlowSolver::set_step_options, py::arg("options"))
      .def("set_next_nodes", &FlowSolver::set_next_nodes, py::arg("nodes"))
      .def("last_solve", &FlowSolver::last_solve)
      .def("set_free_stream", &FlowSolver::set_free_stream, py::arg("free_stream"))
      .def("set_gust_field", &FlowSolver::set_gust_field, py::arg("gust"))
      .def("set_wall_follows_mesh", &FlowSolver::set_wall_follows_mesh, py::arg("group"),
           py::arg("follows") = true)
      .def("gust_field", &FlowSolver::gust_field)
      .def("free_stream", &FlowSolver::free_stream)
      .def("set_load_reference", &FlowSolver::set_load_reference, py::arg("reference"))
      .def("coefficients", &FlowSolver::coefficients, py::arg("groups") = std::vector<int>{})
      .def_property("state", &FlowSolver::state, &FlowSolver::set_state)
      .def_property_readonly("step_count", &FlowSolver::step_count)
      .def("steady_residual_norm", &FlowSolver::steady_residual_norm);
}
