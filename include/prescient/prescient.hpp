// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Umbrella header: the whole prescient library.
#pragma once

#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/blender.hpp>
#include <prescient/anticipation/continuation.hpp>
#include <prescient/anticipation/jump_absorber.hpp>
#include <prescient/anticipation/prediction_composer.hpp>
#include <prescient/anticipation/soft_anticipation.hpp>
#include <prescient/channel/delayed_channel.hpp>
#include <prescient/channel/packet_queue.hpp>
#include <prescient/concepts.hpp>
#include <prescient/control/whole_body_controller.hpp>
#include <prescient/hqp/hierarchical_qp.hpp>
#include <prescient/io/csv.hpp>
#include <prescient/io/model_file.hpp>
#include <prescient/promp/basis.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/demonstration.hpp>
#include <prescient/promp/learn.hpp>
#include <prescient/promp/promp.hpp>
#include <prescient/pipeline/predictor_parts.hpp>
#include <prescient/pipeline/predictor_settings.hpp>
#include <prescient/pipeline/sample_history.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/recognition/recognizer.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/retarget/mvn_body.hpp>
#include <prescient/retarget/retargeting.hpp>
#include <prescient/robot/icub.hpp>
#include <prescient/robot/kinematic_tree.hpp>
#include <prescient/status.hpp>
#include <prescient/timing/time_modulation.hpp>
