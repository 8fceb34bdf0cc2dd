// The kinematics layer of mmc: Model, Data, forward kinematics and Jacobians (Eigen only).
#pragma once

#include <mmc/kinematics/axis_function.hpp>
#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>
#include <mmc/kinematics/model.hpp>
#include <mmc/kinematics/transform.hpp>
