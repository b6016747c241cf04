// demos: see demos.hpp
#include "bipose/sim/sweep_task.hpp"
