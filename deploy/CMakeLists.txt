# Installed configuration: systemd units, default configuration, DDS XML, security scripts.
# `cmake --install build --prefix P` puts binaries in P/bin, units in P/lib/systemd/system,
# configuration in P/etc/kaboum (or /etc/kaboum when the prefix is /usr), docs in
# P/share/doc/kaboum. Units are generated with the installed paths.
set(KABOUM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(KABOUM_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/kaboum)
set(KABOUM_DOCDIR ${CMAKE_INSTALL_FULL_DOCDIR})
set(KABOUM_UNITDIR ${CMAKE_INSTALL_PREFIX}/lib/systemd/system CACHE PATH "systemd unit folder")
foreach(unit kaboumd kaboum-exec)
  configure_file(systemd/${unit}.service.in ${CMAKE_CURRENT_BINARY_DIR}/${unit}.service @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${unit}.service DESTINATION ${KABOUM_UNITDIR})
endforeach()
install(FILES systemd/kaboum.sysusers.conf DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/sysusers.d
        RENAME kaboum.conf)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/config)
  install(DIRECTORY config/ DESTINATION ${KABOUM_CONFDIR})
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dds)
  install(DIRECTORY dds/ DESTINATION ${KABOUM_CONFDIR}/dds)
endif()
install(PROGRAMS security/make-test-pki.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/kaboum/security)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${KABOUM_DOCDIR} OPTIONAL)
