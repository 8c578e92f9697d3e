#pragma once
// --left-topic / --right-topic / --sonar-topic / --camera-info-topic: the topics a tool reads
// from a ROS recording (.mcap, ROS 1 .bag); unset = the defaults of docs/ros.md. Header-only: only the
// tools that open inputs (and link serdp::input) include it.
#include <CLI/CLI.hpp>

#include "input/input.h"

namespace serdp::tools {

inline void AddTopicFlags(CLI::App& app, input::RosTopics& topics) {
  app.add_option("--left-topic", topics.left, "ROS input: left image topic (default /stereo/left/image_raw)")
      ->group("ROS input (.mcap, .bag)");
  app.add_option("--right-topic", topics.right, "ROS input: right image topic (default /stereo/right/image_raw)")
      ->group("ROS input (.mcap, .bag)");
  app.add_option("--sonar-topic", topics.sonar, "ROS input: sonar topic (default /sonar/raw, else /sonar/image)")
      ->group("ROS input (.mcap, .bag)");
  app.add_option("--camera-info-topic", topics.camera_info,
                 "ROS input: left camera_info topic (right: 'left' -> 'right'; default beside the images)")
      ->group("ROS input (.mcap, .bag)");
}

}  // namespace serdp::tools
