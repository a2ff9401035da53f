// SPDX-License-Identifier: GPL-3.0-or-later
// Motion capture: BVH files, forward kinematics, pose vectors and the automatic annotation.
#include "model/training.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/pose_vector.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {
namespace {

py::array_t<double> positions_array(const motion::WorldPose& w) {
  py::array_t<double> out({w.frames, w.joints, 3});
  auto r = out.mutable_unchecked<3>();
  for (int f = 0; f < w.frames; ++f)
    for (int j = 0; j < w.joints; ++j)
      for (int a = 0; a < 3; ++a) r(f, j, a) = w.position(f, j)[a];
  return out;
}

py::array_t<double> quaternion_array(const std::vector<Eigen::Quaterniond>& q, int frames, int joints) {
  py::array_t<double> out({frames, joints, 4});  // (w, x, y, z), Blender's order
  auto r = out.mutable_unchecked<3>();
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const auto& v = q[static_cast<size_t>(f * joints + j)];
      r(f, j, 0) = v.w();
      r(f, j, 1) = v.x();
      r(f, j, 2) = v.y();
      r(f, j, 3) = v.z();
    }
  return out;
}

py::dict annotation_dict(const motion::Annotation& a, const motion::Skeleton& sk) {
  auto wrist_name = [&](int j) { return j >= 0 ? py::cast(sk.joints[static_cast<size_t>(j)].name) : py::none(); };
  py::dict d;
  d["labels"] = int_array(a.labels);
  d["lift"] = a.lift;
  py::list segs;
  for (const auto& s : a.segments) segs.append(py::make_tuple(s.label, s.start, s.length));
  d["segments"] = segs;
  d["wrist_speed"] = a.wrist_speed;
  d["left_wrist"] = wrist_name(a.left.wrist);
  d["right_wrist"] = wrist_name(a.right.wrist);
  return d;
}

motion::PoseLayout layout_for(const motion::Skeleton& skeleton, const std::vector<std::string>& joints) {
  motion::PoseVectorConfig cfg;
  cfg.joints = joints;
  return motion::make_pose_layout(skeleton, cfg);
}

void bind_pose_settings(py::module_& m) {
  using motion::PoseVectorConfig;
  bind_settings<PoseVectorConfig>(m, "PoseConfig",
                                  "Which joints a pose vector covers and the axes of the root's heading "
                                  "(motion/pose_vector.h)")
      .def_readwrite("joints", &PoseVectorConfig::joints,
                     "joint names to cover; empty = every joint with rotation channels")
      .def_readwrite("up_axis", &PoseVectorConfig::up_axis, "0 = X, 1 = Y, 2 = Z (BVH convention: Y up)")
      .def_readwrite("forward_axis", &PoseVectorConfig::forward_axis,
                     "the axis the character faces (default +Z); differs from up_axis");
}

void bind_annotation_settings(py::module_& m) {
  using motion::ActivityConfig;
  using motion::AnnotationConfig;
  bind_settings<ActivityConfig>(m, "ActivityConfig", "The activity scheme's levels (motion/annotation.h)")
      .def_readwrite("speed_thresholds", &ActivityConfig::speed_thresholds,
                     "ascending level boundaries in arm lengths per second")
      .def_readwrite("smoothing_s", &ActivityConfig::smoothing_s, "centred moving average of the speed")
      .def_readwrite("hysteresis", &ActivityConfig::hysteresis, "fraction of a threshold")
      .def_readwrite("min_run_s", &ActivityConfig::min_run_s, "shorter runs are merged into a neighbour")
      .def_readwrite("raised_is_active", &ActivityConfig::raised_is_active, "a raised wrist is at least level 1");
  bind_settings<AnnotationConfig>(m, "AnnotationConfig", "How training frames are labelled (motion/annotation.h)")
      .def_property(
          "scheme", [](const AnnotationConfig& c) { return std::string(motion::annotation_scheme_name(c.scheme)); },
          [](AnnotationConfig& c, const std::string& s) { c.scheme = motion::parse_annotation_scheme(s); },
          "one of annotation_schemes()")
      .def_readwrite("threshold", &AnnotationConfig::threshold, "wrist lift (arm lengths) above which a wrist is raised")
      .def_readwrite("left_wrist", &AnnotationConfig::left_wrist, "joint name; empty: found by name")
      .def_readwrite("right_wrist", &AnnotationConfig::right_wrist, "joint name; empty: found by name")
      .def_readwrite("up_axis", &AnnotationConfig::up_axis, "0, 1 (BVH: Y) or 2")
      .def_readwrite("activity", &AnnotationConfig::activity)
      .def_property_readonly("label_names", [](const AnnotationConfig& c) { return motion::label_names(c); },
                             "the K label names, index = label")
      .def("check", &AnnotationConfig::check, "Raises ValueError on invalid settings.");
  m.def("annotation_schemes", [] {
    py::list out;
    for (const auto& s : motion::annotation_schemes()) out.append(py::make_tuple(s.name, s.title, s.description));
    return out;
  }, "The annotation schemes [(name, title, description)], the default first (the CLI's and the add-on's list).");
}

}  // namespace

void bind_motion(py::module_& m) {
  py::class_<motion::Motion>(m, "Motion", "Skeleton + channel data of a BVH take (channels in degrees / file units)")
      .def_property_readonly("frames", &motion::Motion::frames)
      .def_property_readonly("fps", &motion::Motion::fps)
      .def_readwrite("frame_time", &motion::Motion::frame_time)
      .def_property_readonly("duration", &motion::Motion::duration)
      .def_readwrite("channels", &motion::Motion::channels, "[F][C] channel values")
      .def_property_readonly("joint_names", [](const motion::Motion& mo) {
        std::vector<std::string> n;
        for (const auto& j : mo.skeleton.joints) n.push_back(j.name);
        return n;
      }, "names of all joints, End Sites included (named <parent>_end)")
      .def_property_readonly("parents", [](const motion::Motion& mo) {
        std::vector<int> p;
        for (const auto& j : mo.skeleton.joints) p.push_back(j.parent);
        return p;
      })
      .def_property_readonly("end_site", [](const motion::Motion& mo) {
        std::vector<bool> e;
        for (const auto& j : mo.skeleton.joints) e.push_back(j.end_site);
        return e;
      })
      .def_property_readonly("offsets", [](const motion::Motion& mo) {
        RowMatrix o(static_cast<Eigen::Index>(mo.skeleton.joints.size()), 3);
        for (size_t j = 0; j < mo.skeleton.joints.size(); ++j)
          o.row(static_cast<Eigen::Index>(j)) = mo.skeleton.joints[j].offset.transpose();
        return o;
      }, "[J][3] rest offsets from the parent")
      .def_property_readonly("joint_channels", [](const motion::Motion& mo) {
        std::vector<std::vector<std::string>> c;
        for (const auto& j : mo.skeleton.joints) {
          c.emplace_back();
          for (auto ch : j.channels) c.back().push_back(motion::channel_name(ch));
        }
        return c;
      });

  m.def("read_bvh", &motion::read_bvh, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
        "Reads a BVH file; raises InputError naming the file and line on malformed input.");
  m.def("parse_bvh", &motion::parse_bvh, py::arg("text"), py::arg("source_name") = "<bvh>",
        "Parses BVH text; errors name source_name and the line.");
  m.def("format_bvh", &motion::format_bvh, py::arg("motion"), py::arg("precision") = 6);
  m.def("write_bvh", &motion::write_bvh, py::arg("path"), py::arg("motion"), py::arg("precision") = 6,
        py::call_guard<py::gil_scoped_release>(), "Writes a BVH file atomically.");
  m.def("resample", &motion::resample, py::arg("motion"), py::arg("fps"), py::call_guard<py::gil_scoped_release>(),
        "Resamples to another frame rate (slerp rotations, lerp translations); keeps start and duration.");
  m.def("world_positions", [](const motion::Motion& mo) {
    motion::WorldPose w;
    {
      py::gil_scoped_release nogil;
      w = motion::forward_kinematics(mo.skeleton, motion::decode(mo));
    }
    return positions_array(w);
  }, py::arg("motion"), "Forward kinematics: [F][J][3] world joint positions (End Sites included).");
  m.def("world_rotations", [](const motion::Motion& mo) {
    motion::WorldPose w;
    {
      py::gil_scoped_release nogil;
      w = motion::forward_kinematics(mo.skeleton, motion::decode(mo));
    }
    return quaternion_array(w.rotations, w.frames, w.joints);
  }, py::arg("motion"), "[F][J][4] world joint rotations as quaternions (w, x, y, z).");
  m.def("local_rotations", [](const motion::Motion& mo) {
    const motion::LocalPose p = motion::decode(mo);
    return quaternion_array(p.rotations, p.frames, p.joints);
  }, py::arg("motion"), "[F][J][4] local joint rotations as quaternions (w, x, y, z).");
  m.def("pose_vectors", [](const motion::Motion& mo, const std::vector<std::string>& joints) {
    const motion::PoseLayout layout = layout_for(mo.skeleton, joints);
    RowMatrix Y = motion::to_pose_vectors(mo.skeleton, motion::decode(mo), layout);
    std::vector<std::string> names;
    for (int j : layout.joints) names.push_back(mo.skeleton.joints[static_cast<size_t>(j)].name);
    return py::make_tuple(Y, names);
  }, py::arg("motion"), py::arg("joints") = std::vector<std::string>{},
        "Pose vectors [F][3*J] (exp maps, root heading and translation removed) and the covered joint names.");
  m.def("motion_from_pose_vectors", [](const motion::Motion& base, const RowMatrix& Y, const std::vector<std::string>& joints,
                                       double fps) {
    if (!(fps > 0)) throw std::invalid_argument("fps must be positive");
    motion::Motion out;
    out.skeleton = base.skeleton;
    out.frame_time = 1.0 / fps;
    out.channels = motion::encode(base.skeleton, motion::from_pose_vectors(base.skeleton, Y, layout_for(base.skeleton, joints),
                                                                          motion::decode(base)));
    return out;
  }, py::arg("base"), py::arg("Y"), py::arg("joints"), py::arg("fps"),
        "Inverse of pose_vectors: Y [F][3*J] -> Motion on base's skeleton at fps; uncovered joints and the root\n"
        "translation come from base's first frame (e.g. Model.skeleton).");

  bind_pose_settings(m);
  bind_annotation_settings(m);
  m.def("annotate", [](const motion::Motion& mo, const std::optional<motion::AnnotationConfig>& config, const py::kwargs& overrides) {
    const motion::AnnotationConfig c = settings_with(config, overrides);
    return annotation_dict(motion::annotate(mo, c), mo.skeleton);
  }, py::arg("motion"), py::arg("config") = py::none(),
        "Annotation of every frame: dict(labels, lift [F][2], wrist_speed [F] (arm lengths/s), segments, wrists).\n"
        "config: AnnotationConfig (default: the paper's wrist-height labels); keywords override its fields, e.g.\n"
        "annotate(motion, scheme='activity') or annotate(motion, threshold=0.3).");
  m.def("annotate_bvh", [](const std::string& path, double fps, const std::optional<motion::AnnotationConfig>& config,
                           const py::kwargs& overrides) {
    const motion::AnnotationConfig c = settings_with(config, overrides);
    motion::Motion mo;
    motion::Annotation a;
    {
      py::gil_scoped_release nogil;
      mo = motion::resample(motion::read_bvh(path), fps);
      a = motion::annotate(mo, c, path);
    }
    return annotation_dict(a, mo.skeleton);
  }, py::arg("path"), py::arg("fps") = model::TrainOptions{}.fps, py::arg("config") = py::none(),
        "Reads a BVH file, resamples to fps (default: the model rate) and annotates it (see annotate).");
}

}  // namespace coverbal::python
