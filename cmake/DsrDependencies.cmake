# The Debian packages dsr builds against (tools/install-deps.sh installs them).
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(hwy REQUIRED)
find_package(embree 3 REQUIRED)
# Debian 12's OpenImageIO CMake config needs openimageio-tools (and Qt) installed and lists
# /usr/include/opencv4 even without OpenCV; its pkg-config file needs neither.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OpenImageIO REQUIRED IMPORTED_TARGET OpenImageIO)
# libdeflate (zip chunks, src/output/exr_chunks.cpp) ships no CMake config in Debian 12.
pkg_check_modules(libdeflate REQUIRED IMPORTED_TARGET libdeflate)
