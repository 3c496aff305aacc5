# The one strict YAML reader (ConfigReader, ConfigError) every config file goes
# through; yaml-cpp stays behind it.
find_package(yaml-cpp REQUIRED)
gf_add_library(groundfusion_config config_reader.cc)
target_link_libraries(groundfusion_config PRIVATE yaml-cpp)
gf_add_gtest(config_reader_test ${PROJECT_SOURCE_DIR}/test/config_reader_test.cc groundfusion_config)
