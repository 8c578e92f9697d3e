serdp_add_test(NAME fusion/occupancy SRCS occupancy_test.cpp LIBS serdp::fusion)
serdp_add_test(NAME fusion/oculus_adapter SRCS oculus_adapter_test.cpp LIBS serdp::fusion)
if(TARGET serdp::sim AND TARGET serdp::lsdslam_stereo)
  serdp_add_test(NAME fusion/sim_tank SRCS sim_tank_test.cpp LIBS serdp::fusion serdp::sim serdp::lsdslam_stereo serdp_test_sim TIMEOUT 600)
  serdp_add_test(NAME fusion/serdp_fuse SRCS serdp_fuse_test.cpp LIBS serdp::sim serdp_test_sim TIMEOUT 300)
  add_dependencies(test_fusion_serdp_fuse serdp_fuse serdp_recorder_tool serdp_sim_tool)
endif()
if(TARGET serdp::sim AND TARGET serdp::lsdslam_stereo)
  # Issue 16: the sonar-vs-map scale check (no ground truth) on a sim data set.
  serdp_add_test(NAME fusion/scale_check SRCS scale_check_test.cpp LIBS serdp::fusion serdp::sim serdp_test_sim TIMEOUT 600)
  if(TARGET lsd_slam_cli)
    add_dependencies(test_fusion_scale_check lsd_slam_cli)  # the check in lsd_slam_cli
  endif()
endif()
if(TARGET serdp::sim)
  # Issue 20, fourth pass: the sonar returns the fusion integrates land on the true surfaces.
  serdp_add_test(NAME fusion/sonar_geometry SRCS sonar_geometry_test.cpp LIBS serdp::fusion serdp::sim serdp_test_sim TIMEOUT 300)
endif()
