# ros/mcap: MCAP writer + reader, CDR, the messages. ros/export: a recording as MCAP checked
# by the independent npm reader and read back through input; ros/roundtrip: lsd_slam_cli on
# the .mov and on its MCAP.
serdp_add_test(NAME ros/mcap SRCS mcap_test.cpp LIBS serdp::ros)
if(TARGET serdp::sim AND TARGET serdp::ros_export)
  add_library(serdp_test_ros STATIC ros_test_util.cpp)
  target_link_libraries(serdp_test_ros PUBLIC serdp_test_sim serdp::input serdp::videoencoder GTest::gtest)
  target_include_directories(serdp_test_ros PUBLIC ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  serdp_warnings(serdp_test_ros)
  serdp_add_test(NAME ros/export SRCS export_test.cpp LIBS serdp_test_ros serdp::ros_export serdp::ros opencv_core TIMEOUT 300)
  if(TARGET serdp_player)
    add_dependencies(test_ros_export serdp_player)
  endif()
endif()
if(TARGET serdp_test_ros AND TARGET serdp_player AND TARGET lsd_slam_cli)
  serdp_add_test(NAME ros/roundtrip SRCS roundtrip_test.cpp LIBS serdp_test_ros serdp::ros serdp::core TIMEOUT 300)
  add_dependencies(test_ros_roundtrip serdp_player lsd_slam_cli)
endif()
# ros/bag: ROS 1 bags written by Debian's python3-rosbag (write_bag.py) from a sim data set.
if(TARGET serdp_test_ros AND TARGET lsd_slam_cli AND TARGET serdp::eval)
  serdp_add_test(NAME ros/bag SRCS bag_test.cpp LIBS serdp_test_ros serdp::ros serdp::eval serdp::input opencv_imgcodecs opencv_imgproc TIMEOUT 300)
  target_compile_definitions(test_ros_bag PRIVATE SERDP_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(test_ros_bag lsd_slam_cli)
endif()
# ros/fuse: serdp_fuse on a .mov and on its MCAP (the same fusion), tf_static / camera_info, a
# python3-rosbag bag with pings, --export-mcap.
if(TARGET serdp_test_ros AND TARGET serdp_player AND TARGET serdp_fuse)
  serdp_add_test(NAME ros/fuse SRCS fuse_test.cpp LIBS serdp_test_ros serdp::ros serdp::input serdp::core TIMEOUT 600)
  target_compile_definitions(test_ros_fuse PRIVATE SERDP_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(test_ros_fuse serdp_player serdp_fuse)
endif()
# ros/recorder_camera: serdp_recorder --camera FILE.mcap / FILE.bag.
if(TARGET serdp_test_ros AND TARGET serdp_player AND TARGET serdp_recorder_tool)
  serdp_add_test(NAME ros/recorder_camera SRCS recorder_camera_test.cpp LIBS serdp_test_ros serdp::input serdp::core opencv_core TIMEOUT 300)
  target_compile_definitions(test_ros_recorder_camera PRIVATE SERDP_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(test_ros_recorder_camera serdp_player serdp_recorder_tool)
endif()
