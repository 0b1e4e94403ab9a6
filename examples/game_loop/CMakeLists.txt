# A game build consuming an installed Triage: cmake -DCMAKE_PREFIX_PATH=<prefix> ...
cmake_minimum_required(VERSION 3.25)
project(triage_game_loop LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(triage 0.1 REQUIRED)
add_executable(triage-game-loop main.cpp)
target_link_libraries(triage-game-loop PRIVATE triage::engine)
