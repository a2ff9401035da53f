// SPDX-License-Identifier: GPL-3.0-or-later
// One bind_* function per concern of the core (one file each); module.cpp calls them in this order, so a
// file may use the classes an earlier one bound (settings are bound with their concern).
#pragma once

#include <pybind11/pybind11.h>

namespace coverbal::python {

void bind_common(pybind11::module_& m);  // errors, optimiser and early-stopping settings
void bind_motion(pybind11::module_& m);  // BVH, skeletons, FK, pose vectors, annotation
void bind_audio(pybind11::module_& m);   // speech features
void bind_augment(pybind11::module_& m); // degraded copies of speech for training (audio/augment.h)
void bind_crf(pybind11::module_& m);     // the linear-chain CRF
void bind_gp(pybind11::module_& m);      // GPDM and latent predictors
void bind_synth(pybind11::module_& m);   // segment selection, GP interpolation, resampling
void bind_model(pybind11::module_& m);   // model files, training, generation
void bind_stream(pybind11::module_& m);  // live speech: causal features, labels as a stream gives them
void bind_device(pybind11::module_& m);  // sound devices as live input

}  // namespace coverbal::python
