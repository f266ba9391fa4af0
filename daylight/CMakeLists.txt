# The daylight pipeline (docs/design.md#daylight-pipeline): CIE skies, solar position, HDRI
# analysis, sky classification, sun extraction and correction, backplate alignment. OpenCV is
# its own here: features2d for the alignment, imgproc for drawing the analysis overlay.
brdfkit_library(daylight)
target_link_libraries(daylight PUBLIC brdfkit::data_formats
                      PRIVATE TBB::tbb opencv_core opencv_imgproc opencv_features2d)
