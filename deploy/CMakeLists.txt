# Installed configuration: systemd units, default config, DDS XML (see deploy/README.md).
foreach(dir systemd config dds)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kaboum/${dir})
  endif()
endforeach()
