# cmake -DDIR=core -P CheckCoreHeaders.cmake: fails if any file under DIR includes a header of
# Fast DDS, httplib, protobuf, SQLite, or does file/network/thread/clock I/O
# (snprintf formatting is fine).
file(GLOB_RECURSE files ${DIR}/*.hpp ${DIR}/*.cpp)
set(bad "")
foreach(f IN LISTS files)
  file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include")
  foreach(l IN LISTS lines)
    if(l MATCHES "fastdds|fastrtps|fastcdr|httplib|google/protobuf|sqlite3|<fstream>|<iostream>|<thread>|<chrono>|<mutex>|<filesystem>|sys/socket")
      list(APPEND bad "${f}: ${l}")
    endif()
  endforeach()
  # <cstdio> is allowed for snprintf formatting only.
  file(STRINGS ${f} calls REGEX "fopen|fwrite|fprintf|[^n]printf\\(|puts\\(|std::cout|std::cerr|getenv|system_clock|steady_clock")
  foreach(l IN LISTS calls)
    list(APPEND bad "${f}: ${l}")
  endforeach()
endforeach()
if(bad)
  string(REPLACE ";" "\n" msg "${bad}")
  message(FATAL_ERROR "core/ must stay free of I/O:\n${msg}")
endif()
list(LENGTH files n)
message(STATUS "core/: ${n} files, no I/O headers")
