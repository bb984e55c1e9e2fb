gk_test(gk_device_tests SOURCES uri_test.cpp stored_calibration_test.cpp LIBS gk_device)
