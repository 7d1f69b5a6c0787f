// dewing._core: thin bindings, one submodule per C++ namespace (_core.materials, _core.fe,
// _core.fv, _core.time) with the C++ names unchanged. Defaults, validation messages and
// docstrings for users live in python/dewing; this layer converts and forwards.
#include "array.h"

#include "dewing/common/error.h"

namespace py = pybind11;

void init_time(py::module_& m);
void init_materials(py::module_& m);
void init_fe(py::module_& m);
void init_fv(py::module_& m);
void init_fsi(py::module_& m);
void init_rom(py::module_& m);
void init_control(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "dewing C++ core (use the dewing package, not this module directly)";
  // Exceptions: InvalidArgument -> ValueError; the others -> the classes of dewing.errors.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dewing::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const dewing::InstabilityError& e) {
      py::object cls = py::module_::import("dewing.errors").attr("InstabilityError");
      PyErr_SetObject(cls.ptr(), py::make_tuple(e.what(), e.voltage()).ptr());
    } catch (const dewing::ConvergenceError& e) {
      py::object cls = py::module_::import("dewing.errors").attr("ConvergenceError");
      PyErr_SetObject(cls.ptr(), py::make_tuple(e.what()).ptr());
    } catch (const dewing::Error& e) {
      py::object cls = py::module_::import("dewing.errors").attr("DewingError");
      PyErr_SetObject(cls.ptr(), py::make_tuple(e.what()).ptr());
    }
  });
  auto time = m.def_submodule("time");
  init_time(time);
  auto materials = m.def_submodule("materials");
  init_materials(materials);
  auto fe = m.def_submodule("fe");
  init_fe(fe);
  auto fv = m.def_submodule("fv");
  init_fv(fv);
  auto fsi = m.def_submodule("fsi");
  init_fsi(fsi);
  auto rom = m.def_submodule("rom");
  init_rom(rom);
  auto control = m.def_submodule("control");
  init_control(control);
}
