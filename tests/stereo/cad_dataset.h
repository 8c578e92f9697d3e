#pragma once
// The cad scene's data set as the suite renders it (stereo/slam_scenes, stereo/cad_features,
// stereo/cad_depth): one definition, so the harnesses measure the images the scene test runs on.
#include "sim/dataset.h"
#include "sim/sensor_head.h"

namespace serdp::lsdslam::stereo {

// Flat-shaded boxes and a sphere on a uniform floor from the cad preset's close gantry, 150
// frames (320x240, 20 fps: serdp::test::SimDataset's defaults), no sonar.
inline void CadDatasetOptions(sim::DatasetOptions& o) {
  o.head.sonar_rate = 0;
  o.frames = 150;
  o.head.scene = sim::DefaultCadScene();
  sim::ApplyScenePreset("cad", &o.head);
}

}  // namespace serdp::lsdslam::stereo
