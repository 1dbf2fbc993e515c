# Install-time part of deploy/CMakeLists.txt (runs inside `cmake --install`, so
# CMAKE_INSTALL_PREFIX is the prefix given there, e.g. `--prefix P`): generates the systemd
# units with the installed paths and installs the configuration, where prefix /usr means
# configuration in /etc/kaboum (Debian policy) and any other prefix P means P/etc/kaboum.
# Inputs set by the caller: KABOUM_DEPLOY_SRC, KABOUM_DEPLOY_BIN, KABOUM_REL_BINDIR,
# KABOUM_REL_SYSCONFDIR, KABOUM_REL_DOCDIR, KABOUM_UNITDIR_OVERRIDE (empty: P/lib/systemd/system).
set(_prefix "${CMAKE_INSTALL_PREFIX}")
if(_prefix STREQUAL "/usr")
  set(KABOUM_CONFDIR "/etc/kaboum")
else()
  set(KABOUM_CONFDIR "${_prefix}/${KABOUM_REL_SYSCONFDIR}/kaboum")
endif()
set(KABOUM_BINDIR "${_prefix}/${KABOUM_REL_BINDIR}")
set(KABOUM_DOCDIR "${_prefix}/${KABOUM_REL_DOCDIR}")
if(KABOUM_UNITDIR_OVERRIDE)
  set(_unitdir "${KABOUM_UNITDIR_OVERRIDE}")
else()
  set(_unitdir "${_prefix}/lib/systemd/system")
endif()
foreach(_unit kaboumd kaboum-exec)
  configure_file("${KABOUM_DEPLOY_SRC}/systemd/${_unit}.service.in"
                 "${KABOUM_DEPLOY_BIN}/installed/${_unit}.service" @ONLY)
  file(INSTALL "${KABOUM_DEPLOY_BIN}/installed/${_unit}.service" DESTINATION "${_unitdir}")
endforeach()
file(INSTALL "${KABOUM_DEPLOY_SRC}/config/" DESTINATION "${KABOUM_CONFDIR}")
file(INSTALL "${KABOUM_DEPLOY_SRC}/dds/" DESTINATION "${KABOUM_CONFDIR}/dds")
