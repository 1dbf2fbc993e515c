# Installed configuration: systemd units, default configuration, DDS XML, security scripts.
# `cmake --install build --prefix P` puts binaries in P/bin, units in P/lib/systemd/system,
# configuration in P/etc/kaboum (or /etc/kaboum when the prefix is /usr), docs in
# P/share/doc/kaboum, demo data in P/share/kaboum/data. Units are generated with the
# installed paths at install time, so --prefix relocates everything.
# Build-tree units (configure-time prefix), checked by the ctest systemd_units_verify.
set(KABOUM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(KABOUM_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/kaboum)
set(KABOUM_DOCDIR ${CMAKE_INSTALL_FULL_DOCDIR})
set(KABOUM_SYSTEMD_UNITDIR "" CACHE PATH "systemd unit folder (empty: <install prefix>/lib/systemd/system)")
foreach(unit kaboumd kaboum-exec)
  configure_file(systemd/${unit}.service.in ${CMAKE_CURRENT_BINARY_DIR}/${unit}.service @ONLY)
endforeach()
# Installed units and configuration follow the prefix given at install time
# (`cmake --install build --prefix P`): see install-paths.cmake.
install(CODE "
  set(KABOUM_DEPLOY_SRC \"${CMAKE_CURRENT_SOURCE_DIR}\")
  set(KABOUM_DEPLOY_BIN \"${CMAKE_CURRENT_BINARY_DIR}\")
  set(KABOUM_REL_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
  set(KABOUM_REL_SYSCONFDIR \"${CMAKE_INSTALL_SYSCONFDIR}\")
  set(KABOUM_REL_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")
  set(KABOUM_UNITDIR_OVERRIDE \"${KABOUM_SYSTEMD_UNITDIR}\")
  include(\"${CMAKE_CURRENT_SOURCE_DIR}/install-paths.cmake\")")
install(FILES systemd/kaboum.sysusers.conf DESTINATION lib/sysusers.d RENAME kaboum.conf)
# Demo scenarios and domains (`kaboum demo` finds them in P/share/kaboum/data).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/demo ${PROJECT_SOURCE_DIR}/data/domains
        DESTINATION ${CMAKE_INSTALL_DATADIR}/kaboum/data)
# TAMP scenarios (`kaboum demo` runs BARTENDER from P/share/kaboum/scenarios, which is
# kaboumd's scene root there: --scene-root / scene_roots).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/kaboum)
install(PROGRAMS security/make-test-pki.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/kaboum/security)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
