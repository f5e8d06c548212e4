# Cross-compiling phongref for aarch64 (64-bit Arm Linux) with Debian's g++-aarch64-linux-gnu, and
# running the built tests under qemu-user: the "aarch64" preset of CMakePresets.json.
# Not for: a native aarch64 machine (configure there as on x86-64) or the arm64 libraries
# themselves, which scripts/arm64-sysroot.sh unpacks into PHONGREF_ARM64_ROOT.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(PHONGREF_ARM64_ROOT /opt/phongref-arm64 CACHE PATH "Debian's arm64 -dev packages, unpacked (scripts/arm64-sysroot.sh)")
set(libdir ${PHONGREF_ARM64_ROOT}/usr/lib/aarch64-linux-gnu)
set(rootlibdir ${PHONGREF_ARM64_ROOT}/lib/aarch64-linux-gnu)  # zlib1g's libz.so.1 is there

# Libraries and their CMake packages from the unpacked arm64 packages (GTest, tinyobjloader) or
# the cross toolchain's own (libc, libstdc++); headers may also come from the host's /usr/include,
# where the header-only libraries (nlohmann-json, CLI11, tinygltf, valijson) are the same for every
# architecture, as is their CMake package in /usr/share/cmake. Programs (pkg-config, python) are
# the host's.
set(CMAKE_FIND_ROOT_PATH ${PHONGREF_ARM64_ROOT} /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# pkg-config (OpenEXR, tomlplusplus) reads only the arm64 .pc files, their paths under the root.
set(ENV{PKG_CONFIG_LIBDIR} ${libdir}/pkgconfig:${PHONGREF_ARM64_ROOT}/usr/share/pkgconfig)
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${PHONGREF_ARM64_ROOT})

# The unpacked libraries are not where the loader looks: name them at link time (the libraries
# they need in turn, such as Imath under OpenEXR) and at run time, for qemu's guest only.
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${libdir}:${rootlibdir}")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "-Wl,-rpath-link,${libdir}:${rootlibdir}")
set(CMAKE_MODULE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${libdir}:${rootlibdir}")
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=${libdir}:${rootlibdir})
