serdp_add_test(NAME lsdslam/geometry SRCS geometry_test.cpp LIBS serdp::lsdslam TIMEOUT 60)
serdp_add_test(NAME lsdslam/tracking SRCS tracking_test.cpp LIBS serdp::lsdslam serdp::sim TBB::tbb TIMEOUT 120)
serdp_add_test(NAME lsdslam/depth_map SRCS depth_map_test.cpp LIBS serdp::lsdslam serdp::sim TBB::tbb TIMEOUT 120)
serdp_add_test(NAME lsdslam/system SRCS system_test.cpp LIBS serdp::lsdslam serdp::sim TBB::tbb TIMEOUT 300)
