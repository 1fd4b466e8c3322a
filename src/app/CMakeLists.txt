add_executable(inkpass
  main.cpp
  convert_command.cpp
  diff_command.cpp
  info_command.cpp
)
target_link_libraries(inkpass PRIVATE inkpass_io inkpass_core CLI11::CLI11 inkpass_warnings)
