serdp_add_test(NAME stereo/middlebury SRCS middlebury_test.cpp LIBS serdp::lsdslam_stereo opencv_imgcodecs)
serdp_add_test(NAME stereo/euroc SRCS euroc_test.cpp LIBS serdp::lsdslam_stereo opencv_imgcodecs opencv_features2d)
serdp_add_test(NAME stereo/illumination SRCS illumination_test.cpp LIBS serdp::lsdslam_stereo opencv_imgproc)
serdp_add_test(NAME stereo/formats SRCS formats_test.cpp LIBS serdp::lsdslam_stereo)
if(TARGET serdp_stereo)
  add_dependencies(test_stereo_formats serdp_stereo)
endif()
serdp_add_test(NAME stereo/slam_euroc SRCS slam_euroc_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval TIMEOUT 180)
serdp_add_test(NAME stereo/slam_orbit SRCS slam_orbit_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim TIMEOUT 240)
if(TARGET lsd_slam_cli)
  add_dependencies(test_stereo_slam_orbit lsd_slam_cli)
endif()
# The real-time case drops frames when other tests load the machine.
set_tests_properties(stereo/slam_orbit PROPERTIES RUN_SERIAL TRUE)
# Issue 22: offline threaded == sequential under two busy loops; real time with a starved mapper.
serdp_add_test(NAME stereo/slam_load SRCS slam_load_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval TIMEOUT 900)
foreach(tool serdp_sim_tool lsd_slam_cli)
  if(TARGET ${tool})
    add_dependencies(test_stereo_slam_load ${tool})
  endif()
endforeach()
# It starts its own CPU load and a real-time run: alone on the machine's two cores.
set_tests_properties(stereo/slam_load PROPERTIES RUN_SERIAL TRUE)
# Issue 16: the disparity range from --min-depth, and the warning when a range cuts the scene.
serdp_add_test(NAME stereo/disparity_range SRCS disparity_range_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim TIMEOUT 240)
if(TARGET lsd_slam_cli)
  add_dependencies(test_stereo_disparity_range lsd_slam_cli)
endif()
# Issue 16 item 2: the dense matcher's variance against the simulator's ground-truth depth.
serdp_add_test(NAME stereo/sgm_sim SRCS sgm_sim_test.cpp LIBS serdp::lsdslam_stereo serdp::sim TIMEOUT 240)
# Issue 16 item 3: scenes unlike ours (cad, wide baseline, narrow lens).
serdp_add_test(NAME stereo/slam_scenes SRCS slam_scenes_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim TIMEOUT 600)
# Issue 16 item 6: turbid water (0.5 tracks; 1.0 and 2.5 /m never a confident wrong pose).
serdp_add_test(NAME stereo/slam_turbid SRCS slam_turbid_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim TIMEOUT 240)
# Issue 16 item 5: the mono two-view initialisation against the simulator's ground truth.
serdp_add_test(NAME stereo/two_view_init SRCS two_view_init_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim opencv_imgcodecs TIMEOUT 240)
# Issue 16 item 3, third pass: sparse stereo features between the cad scene's keyframes.
serdp_add_test(NAME stereo/cad_features SRCS cad_features_test.cpp stereo_features.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim opencv_imgproc opencv_calib3d opencv_video TIMEOUT 300)
# Issue 16 item 3, fourth pass: the cad scene's keyframe depth and pairs against the sim's truth.
serdp_add_test(NAME stereo/cad_depth SRCS cad_depth_test.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval serdp::sim serdp_test_sim opencv_imgcodecs TIMEOUT 300)
