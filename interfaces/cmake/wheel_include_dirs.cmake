# Shared by the generated interface packages in interfaces/ (include after
# rosidl_generate_interfaces).
#
# The PyPI wheels' exported targets (e.g. geometry_msgs::geometry_msgs__rosidl_generator_py)
# carry the include directories of the machine they were built on (/opt/python/cp311-cp311/...
# for the Python and NumPy headers). CMake refuses targets that include non-existent paths, so
# replace those entries of every imported target with this machine's Python and NumPy headers.
# Included last, so targets imported inside rosidl_generate_interfaces are covered too.
get_property(_mg_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_mg_target IN LISTS _mg_imported)
  get_target_property(_mg_dirs ${_mg_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _mg_dirs)
    continue()
  endif()
  set(_mg_kept "")
  set(_mg_dropped FALSE)
  foreach(_mg_dir IN LISTS _mg_dirs)
    if(_mg_dir MATCHES "^/opt/python/" AND NOT EXISTS "${_mg_dir}")
      set(_mg_dropped TRUE)
    else()
      list(APPEND _mg_kept "${_mg_dir}")
    endif()
  endforeach()
  if(_mg_dropped)
    list(APPEND _mg_kept ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    list(REMOVE_DUPLICATES _mg_kept)
    set_target_properties(${_mg_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mg_kept}")
    message(STATUS "${PROJECT_NAME}: replaced build-machine include paths of ${_mg_target}")
  endif()
endforeach()
