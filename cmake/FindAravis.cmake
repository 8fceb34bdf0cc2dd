# FindAravis: Aravis 0.8 (GigE Vision and USB3 Vision cameras) through pkg-config's aravis-0.8.
# Defines Aravis_FOUND, Aravis_VERSION and the imported target Aravis::Aravis (headers, libraries and glib/gio).
# Debian: libaravis-dev; its aravis-0.8.pc lists libusb-1.0 as Requires.private, so pkg-config also needs
# libusb-1.0-0-dev to answer.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PC_ARAVIS QUIET aravis-0.8)
endif()
set(Aravis_VERSION ${PC_ARAVIS_VERSION})
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Aravis REQUIRED_VARS PC_ARAVIS_FOUND PC_ARAVIS_LIBRARIES VERSION_VAR Aravis_VERSION)
if(Aravis_FOUND AND NOT TARGET Aravis::Aravis)
  # Full paths of the libraries, so that the target does not depend on pkg-config's search path at link time.
  set(_mmc_aravis_libraries)
  foreach(_lib IN LISTS PC_ARAVIS_LIBRARIES)
    find_library(_mmc_aravis_lib_${_lib} NAMES ${_lib} HINTS ${PC_ARAVIS_LIBRARY_DIRS})
    if(_mmc_aravis_lib_${_lib})
      list(APPEND _mmc_aravis_libraries ${_mmc_aravis_lib_${_lib}})
    else()
      list(APPEND _mmc_aravis_libraries ${_lib})
    endif()
  endforeach()
  add_library(Aravis::Aravis INTERFACE IMPORTED)
  set_target_properties(Aravis::Aravis PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${PC_ARAVIS_INCLUDE_DIRS}"
    INTERFACE_COMPILE_OPTIONS "${PC_ARAVIS_CFLAGS_OTHER}"
    INTERFACE_LINK_LIBRARIES "${_mmc_aravis_libraries}")
  unset(_mmc_aravis_libraries)
endif()
