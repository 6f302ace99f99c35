#pragma once
// The whole public API of bnr.
#include "bnr/context.hpp"
#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/pass_timings.hpp"
#include "bnr/mask.hpp"
#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/settings.hpp"
