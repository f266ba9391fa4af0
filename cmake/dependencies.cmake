# System dependencies, all Debian 12 packages (scripts/setup.sh installs them). Found here once
# so every module links the same imported targets.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(TBB REQUIRED)
find_package(GTest REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
# acquisition/: GenICam cameras (USB3 Vision, GigE Vision) through Aravis (docs/camera.md). Only
# acquisition/src/camera_aravis*.cpp and the Aravis tests see arv.h.
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8>=0.8.20)
# fitting/ (Ceres) and render/ (Embree, tinyobjloader, OpenCV).
find_package(Ceres 2.1 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
# Optional (docs/scaling.md): Open MPI for `brdfkit render --mpi`. Only cli/render_mpi.cpp sees mpi.h
# and links it (cli/CMakeLists.txt); without it, --mpi says how to get it.
find_package(MPI COMPONENTS CXX)
