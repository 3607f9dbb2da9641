# Included by ctest after every gtest binary's tests are added (the last
# TEST_INCLUDE_FILES entry of tests/CMakeLists.txt): the seconds the longest
# gtest tests take, as their COST. The script tests (api.python_client.*,
# web.dashboard, lint.thread_safety, deploy.package) set theirs in
# tests/CMakeLists.txt, since ctest adds them after every include file.
# ctest -j starts the costliest tests first, but it knows their times only
# from an earlier run in the same build folder
# (Testing/Temporary/CTestCostData.txt, which then takes precedence). On a
# fresh CI machine every COST would be 0 and a 45 s test could start last,
# with one core idle while it runs. Names of tests that no longer exist are
# ignored; keep the list to tests over ~5 s (seconds on the 2-core CI
# machine; only their order matters).
# ltnav_sanitize is set by the including file (the build's LTNAV_SANITIZE):
# there each gtest suite is one ctest test (cmake/gtest_suites.cmake).
if(ltnav_sanitize)
  set(ltnav_costs
    Repeater 90  ExperimentCommandTest 30  OperationsTest 30  Teacher 30
    RouteWindow 27  ServeConfig 20  P2osBaseTest 20  ExperimentTest 18
    ZinfEstimator 12  TeacherValueBudget 12  RepeatFaultTest 11
    LtMapValue 10  FoxgloveProtocol 10  RouterTest 9  Authenticator 8)
else()
  set(ltnav_costs
    RingRims.SharedSetsRightOrRefusedNeverWrong 45
    TeachRepeatSim.RouteWindowHoldsWithinTwoDegrees 20
    TeachRepeatRendered.IndoorLabThroughImagesReachesTheGoalAtTrimZeroAndTwo 16
    OpsApiTest.AMissionPlannersDay 16
    TeachRepeatSim.RouteFrameHoldsWithinTwoDegrees 10
    RenderedOpsApiTest.TeachAndRepeatHomeThroughImages 10
    BenchServer.LastLineIsJsonWithTheIssuesKeys 9
    CliFlagsTest.EveryUsageErrorExitsTwoNamingTheFlagOnStderr 9
    OpsApiTest.ARepeatsTraceTheRouteGeometryAndThePlotComeOut 5
    VisionAnySize.IdentityAndRotationAtHalfToFourTimesNativeSize 5)
endif()
while(ltnav_costs)
  list(POP_FRONT ltnav_costs ltnav_cost_test ltnav_cost_seconds)
  set_tests_properties("${ltnav_cost_test}" PROPERTIES
    COST ${ltnav_cost_seconds})
endwhile()
