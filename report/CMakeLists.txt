brdfkit_library(report)
# core for Result/format helpers; data_formats PRIVATE only for write_file_atomic (file_io.h),
# so the report is written with the same synced temp-file-and-rename as every other output.
target_link_libraries(report PUBLIC brdfkit::core PRIVATE brdfkit::data_formats)
