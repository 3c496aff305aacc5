# What the map predicts a camera sees and its image pyramid: produced by
# mapping (SurfelMap::predict), aligned against by tracking.
gf_add_library(groundfusion_prediction model_prediction.cc)
target_link_libraries(groundfusion_prediction PUBLIC groundfusion_camera groundfusion_geometry)
# FP exception flags are never read: lets the gradients' branch-free row
# loop vectorise (values unchanged, no reassociation).
set_source_files_properties(model_prediction.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
