# m2as_agents: DQN agent, replay buffers, n-step returns and the policy interface (docs/design.md#dqn, #evaluation).
# Uses torch_modules; knows nothing of files or configs.
file(GLOB M2AS_AGENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
m2as_library(m2as_agents agents ${M2AS_AGENT_SOURCES})
target_link_libraries(m2as_agents PUBLIC m2as_torch_modules m2as_data fmt::fmt)
