# gf_native_arch(): compile the calling project for the build machine's CPU.
#
# The hot loops (tracker reduction, fusion, prediction, the simulator's
# rasteriser) are written for the compiler to vectorise: -march=native gives
# them AVX2/FMA where the machine has them. AVX-512 is left out (GCC 12 warns
# inside Eigen's AVX-512 code, and it gains nothing here). Eigen's alignment
# stays at SSE's 16 bytes, as in the ROS packages and PCL, which are compiled
# without these flags: with AVX it would be 32, and the Eigen members of the
# core's types (and Eigen's aligned heap blocks) would differ between the core
# and its users. Configure with -DGF_NATIVE_ARCH=OFF for binaries that must run
# on another CPU than the one that built them.
#
# Exported to the packages that depend on groundfusion_core (catkin CFG_EXTRAS).
option(GF_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" ON)
macro(gf_native_arch)
  if(GF_NATIVE_ARCH)
    include(CheckCXXCompilerFlag)
    check_cxx_compiler_flag("-march=native" GF_HAVE_MARCH_NATIVE)
    if(GF_HAVE_MARCH_NATIVE)
      add_compile_options(-march=native -DEIGEN_MAX_ALIGN_BYTES=16)
      if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
        add_compile_options(-mno-avx512f)
      endif()
    endif()
  endif()
endmacro()
