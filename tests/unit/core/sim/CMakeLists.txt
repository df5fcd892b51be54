gaitd_test(test_sim SOURCES test_scenario.cpp test_sensor_model.cpp test_paper_tables.cpp test_bit_identity.cpp test_kinematics.cpp test_gait.cpp
                       test_rotating_sensor.cpp test_output_filter.cpp test_foot_swing.cpp LIBS gaitd_core LABELS unit)
target_compile_definitions(test_sim PRIVATE GAITD_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
