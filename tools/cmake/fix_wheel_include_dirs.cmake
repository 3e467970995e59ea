# Injected into every package with -DCMAKE_PROJECT_INCLUDE (see tools/colcon-defaults.yaml).
#
# The ROS 2 wheels were built in a manylinux container, and their exported CMake targets name
# /opt/python/cp311-cp311/... include directories that do not exist here, so CMake refuses to
# generate. At the end of configuration, rewrite those paths of every imported target to the
# real Python and NumPy include directories. The venv itself is left untouched.
find_package(Python3 COMPONENTS Interpreter Development NumPy QUIET)

function(_payload_fix_wheel_include_dirs)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  _payload_collect_imported(_all "${CMAKE_SOURCE_DIR}")
  foreach(_t IN LISTS _all)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^/opt/python/.*/numpy/_core/include")
        list(APPEND _new "${Python3_NumPy_INCLUDE_DIRS}")
        set(_changed TRUE)
      elseif(_d MATCHES "^/opt/python/")
        list(APPEND _new "${Python3_INCLUDE_DIRS}")
        set(_changed TRUE)
      else()
        list(APPEND _new "${_d}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
    endif()
  endforeach()
endfunction()

function(_payload_collect_imported out dir)
  get_property(_t DIRECTORY "${dir}" PROPERTY IMPORTED_TARGETS)
  get_property(_subs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(_s IN LISTS _subs)
    _payload_collect_imported(_st "${_s}")
    list(APPEND _t ${_st})
  endforeach()
  set(${out} ${_t} PARENT_SCOPE)
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _payload_fix_wheel_include_dirs)
