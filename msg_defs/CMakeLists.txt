cmake_minimum_required(VERSION 3.16)
project(kroco_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperState.msg"
  "msg/ContactWindow.msg"
  "msg/SkillLabel.msg"
  "msg/SkillCorrection.msg"
  "msg/SkillCorrectionReceipt.msg"
  "msg/SkillAnnotation.msg"
  "msg/SkillInstance.msg"
  "srv/GetModelInfo.srv"
  "srv/RollbackModel.srv"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs
)

# The pip wheels' exported *__rosidl_generator_py targets carry include directories
# from the machine they were built on (/opt/python/...). Point them at this
# interpreter's Python and NumPy headers instead, or generation fails with
# "includes non-existent path".
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_directory_property(_imported IMPORTED_TARGETS)
foreach(tgt IN LISTS _imported)
  if(tgt MATCHES "__rosidl_generator_py$")
    set_target_properties(${tgt} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
