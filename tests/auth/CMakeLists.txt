# server/auth's primitives on their own (tokens, cookies, constant-time compare, SipHash).
ivie_add_test(test_auth SOURCES test_auth.cpp LIBS ivie_server_auth)
