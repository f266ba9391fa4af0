# The path tracer (docs/rendering.md). A scene that asks for sun extraction or a backplate runs
# the daylight pipeline while it is built, hence daylight; rendering itself is Embree and TBB.
brdfkit_library(render)
target_link_libraries(render PUBLIC brdfkit::data_formats brdfkit::daylight
                      PRIVATE embree tinyobjloader::tinyobjloader TBB::tbb)
