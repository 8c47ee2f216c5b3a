# synth: deterministic procedural-scene ray tracer writing 360VO-style logs.
odgs_add_library(odgs_synth ${CMAKE_CURRENT_SOURCE_DIR})
odgs_link(odgs_synth PUBLIC odgs_capture)
odgs_link(odgs_synth PRIVATE nlohmann_json::nlohmann_json)  # synth.json, transforms.json
