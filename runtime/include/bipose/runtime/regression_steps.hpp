// The steps of a reproduction, one header per concept, in the order a tick
// takes them (bimanual_product_then_gmr.hpp, bimanual_gmr_then_product.hpp,
// generic.hpp):
//   hemisphere.hpp    the poses aligned to the model's references, and the
//                     hemisphere rule between two frames' predictions;
//   frame_blocks.hpp  the frames' blocks, one frame in another's coordinates,
//                     A v + b and A v;
//   the products: bimanual_kernels.hpp (congruence, information vector,
//                     conditioning on t);
//   time_weights.hpp  the GMR weights from the time marginals;
//   gmr.hpp           GMR over conditioned products or within one frame, and
//                     the output's quaternion blocks normalised.
#pragma once

#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/frame_blocks.hpp"
#include "bipose/runtime/gmr.hpp"
#include "bipose/runtime/hemisphere.hpp"
#include "bipose/runtime/time_weights.hpp"
