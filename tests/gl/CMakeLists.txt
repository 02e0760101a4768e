ivie_add_test(test_gl SOURCES test_gl.cpp LIBS ivie_gl Threads::Threads)
