// SPDX-License-Identifier: GPL-3.0-or-later
// _coverbal: the Python face of the core. See bindings.h for the files, support.h for what they share, and
// _coverbal.pyi for the types (checked against this module by the tests).
#include "python/bindings.h"

PYBIND11_MODULE(_coverbal, m) {
  using namespace coverbal::python;
  m.doc() = "Coverbal native core: BVH I/O, speech features, CRF, GPDM, gesture synthesis";
  m.attr("__version__") = COVERBAL_VERSION;
  bind_common(m);
  bind_motion(m);
  bind_audio(m);
  bind_augment(m);
  bind_crf(m);
  bind_gp(m);
  bind_synth(m);
  bind_model(m);
  bind_stream(m);
  bind_device(m);
}
