# What the map predicts a camera sees and its image pyramid: produced by
# mapping (SurfelMap::predict), aligned against by tracking.
gf_add_library(groundfusion_prediction model_prediction.cc)
target_link_libraries(groundfusion_prediction PUBLIC groundfusion_camera groundfusion_geometry)
