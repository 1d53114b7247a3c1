cmake_minimum_required(VERSION 3.16)
project(grasp_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# The PyPI wheels of ROS 2 export the include directory of the machine that built them
# (/opt/python/cp3xx-.../include/python3.x), which does not exist here and breaks CMake's
# generate step. Drop such paths from the imported targets and use this machine's Python
# and NumPy headers instead. On a regular ROS 2 install nothing matches and this is a no-op.
option(GRASP_FIX_WHEEL_INCLUDES "Repair include paths exported by the ROS 2 PyPI wheels" ON)
if(GRASP_FIX_WHEEL_INCLUDES)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_pkg builtin_interfaces std_msgs geometry_msgs sensor_msgs action_msgs
               unique_identifier_msgs service_msgs)
    list(APPEND _scan_dirs "${${_pkg}_DIR}")
  endforeach()
  macro(_grasp_fix_target _tgt)
    get_target_property(_inc ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
    if(_inc)
      set(_new "")
      set(_changed FALSE)
      foreach(_d ${_inc})
        if(_d MATCHES "^/opt/python/")
          set(_changed TRUE)
        else()
          list(APPEND _new "${_d}")
        endif()
      endforeach()
      if(_changed)
        list(APPEND _new ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
        set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      endif()
    endif()
  endmacro()
endif()

set(msg_files
  "msg/FingerGrasp.msg"
  "msg/Contact.msg"
  "msg/ContactArray.msg"
  "msg/GraspQuality.msg"
)
set(srv_files
  "srv/PlanGrasp.srv"
  "srv/SetObject.srv"
)
set(action_files
  "action/Reach.action"
  "action/Grasp.action"
)

if(GRASP_FIX_WHEEL_INCLUDES)
  # Every imported target known at this point (message packages found above).
  get_property(_all_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_t ${_all_targets})
    _grasp_fix_target(${_t})
  endforeach()
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  ${action_files}
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs sensor_msgs action_msgs
)

if(GRASP_FIX_WHEEL_INCLUDES)
  get_property(_all_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_t ${_all_targets})
    _grasp_fix_target(${_t})
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
