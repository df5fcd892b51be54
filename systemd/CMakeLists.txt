# Unit files, sysusers.d, tmpfiles.d and udev rules, installed by `cmake --install`.
