brdfkit_library(core)
target_link_libraries(core PUBLIC Threads::Threads)
