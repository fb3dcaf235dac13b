# pinocchio's C++ DLS loop on posefield's arm (benchmarks/peers_cpp.py builds and runs it).
#
#   cmake -S benchmarks/peers_cpp -B benchmarks/peers_cpp/build -DCMAKE_BUILD_TYPE=Release \
#         -DCMAKE_PREFIX_PATH="$(python -m cmeel cmake)"
#   cmake --build benchmarks/peers_cpp/build
#
# CMAKE_PREFIX_PATH is the `pin` wheel's cmeel prefix: pinocchio's headers, libraries and
# CMake config, with those of its dependencies (cmeel-eigen, cmeel-boost, cmeel-urdfdom, ...).
cmake_minimum_required(VERSION 3.16)
project(posefield_peers_cpp LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  # Release defines NDEBUG, which turns off pinocchio's model/data consistency asserts: a
  # debug build would time those checks, not the algorithm.
  set(CMAKE_BUILD_TYPE Release)
endif()
# The prefix holds Boost's own CMake config; CMake's FindBoost module predates Boost 1.90 and
# only warns about it.
set(CMAKE_FIND_PACKAGE_PREFER_CONFIG ON)

find_package(pinocchio REQUIRED)

add_executable(peers_dls dls.cpp)
# pinocchio_default: the algorithms alone, without the collision, parser or visualiser parts.
target_link_libraries(peers_dls PRIVATE pinocchio::pinocchio_default)
# -O3 but no -march=native (nor -mavx2): the program shares Model, Data and SE3 objects with the
# wheel's libpinocchio_default, built for generic x86-64, and Eigen's AVX code paths change
# what those objects look like; with them the program crashes (freeing a bad pointer) even with
# EIGEN_MAX_ALIGN_BYTES=16. pinocchio's algorithms for double run inside that library anyway
# (explicit instantiations), and posefield's core is built for generic x86-64 too.
target_compile_options(peers_dls PRIVATE -O3 -Wall -Wextra)
target_compile_definitions(peers_dls PRIVATE PEERS_FLAGS="${CMAKE_BUILD_TYPE} -O3, generic x86-64")
