# Examples built with the project (so CI builds them). Each uses only what a
# third party would: Cyclone DDS and the IDL of idl/, no tomsweep library.
add_subdirectory(c_reader)
