# Unit files, sysusers.d, tmpfiles.d and udev rules, installed by `cmake --install`.
# Paths follow the install prefix; systemd, sysusers, tmpfiles and udev all read
# <prefix>/lib/... for prefix /usr and /usr/local. Distribution packages may override them.
include(GNUInstallDirs)
set(GAITD_SYSTEMD_UNITDIR "${CMAKE_INSTALL_PREFIX}/lib/systemd/system" CACHE PATH "systemd system unit directory")
set(GAITD_SYSUSERSDIR "${CMAKE_INSTALL_PREFIX}/lib/sysusers.d" CACHE PATH "sysusers.d directory")
set(GAITD_TMPFILESDIR "${CMAKE_INSTALL_PREFIX}/lib/tmpfiles.d" CACHE PATH "tmpfiles.d directory")
set(GAITD_UDEVRULESDIR "${CMAKE_INSTALL_PREFIX}/lib/udev/rules.d" CACHE PATH "udev rules directory")

set(GAITD_SBINDIR "${CMAKE_INSTALL_FULL_SBINDIR}")
set(GAITD_DOCDIR "${CMAKE_INSTALL_FULL_DOCDIR}")
configure_file(gaitd.service.in ${CMAKE_CURRENT_BINARY_DIR}/gaitd.service @ONLY)

install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gaitd.service gaitd.socket DESTINATION ${GAITD_SYSTEMD_UNITDIR})
install(FILES gaitd.sysusers DESTINATION ${GAITD_SYSUSERSDIR} RENAME gaitd.conf)
install(FILES gaitd.tmpfiles DESTINATION ${GAITD_TMPFILESDIR} RENAME gaitd.conf)
install(FILES 70-gaitd.rules DESTINATION ${GAITD_UDEVRULESDIR})
# The example configuration goes with the documentation: /etc/gaitd/gaitd.toml is the admin's.
install(FILES gaitd.toml DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME gaitd.toml.example)
foreach(doc SERVICE.md CONFIGURATION.md)
  if(EXISTS ${PROJECT_SOURCE_DIR}/docs/${doc})
    install(FILES ${PROJECT_SOURCE_DIR}/docs/${doc} DESTINATION ${CMAKE_INSTALL_DOCDIR})
  endif()
endforeach()
