include(/usr/lib/x86_64-linux-gnu/cmake/GTest/GTestConfigVersion.cmake)
