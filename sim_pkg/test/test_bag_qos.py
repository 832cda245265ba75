"""Unit tests for sim_pkg.bag.qos (no rclpy): the QoS YAML rosbag2 Jazzy writes (qos.cpp,
written out by hand) and its request / offer adaptation."""
from sim_pkg.bag.qos import (DURATION_INFINITE, QosProfile, adapt_offer_to_recorded_offers,
                             adapt_request_to_offers, dump_qos_profiles, parse_qos_profiles)

JAZZY_QOS_TEXT = """- history: unknown
  depth: 0
  reliability: reliable
  durability: transient_local
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""

LATCHED = QosProfile(history='unknown', depth=0, reliability='reliable',
                     durability='transient_local', deadline=DURATION_INFINITE,
                     lifespan=DURATION_INFINITE, liveliness='automatic',
                     liveliness_lease_duration=DURATION_INFINITE)


def test_qos_yaml_is_what_jazzy_writes_and_reads_back():
    assert dump_qos_profiles([LATCHED]) == JAZZY_QOS_TEXT
    assert parse_qos_profiles(JAZZY_QOS_TEXT) == [LATCHED]
    two = dump_qos_profiles([LATCHED, QosProfile()])
    assert two.count('- history:') == 2
    assert parse_qos_profiles(two) == [LATCHED, QosProfile()]
    assert parse_qos_profiles('') == []


def test_qos_reads_pre_jazzy_integer_policies_and_foxy_infinity():
    # Humble (metadata version <= 8) wrote enum values; Foxy Fast DDS wrote 2147483647/4294967295
    humble = ('- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n'
              '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
              '  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n'
              '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
              '  avoid_ros_namespace_conventions: false')
    (q,) = parse_qos_profiles(humble)
    assert (q.history, q.reliability, q.durability, q.liveliness) == (
        'unknown', 'best_effort', 'volatile', 'automatic')
    assert q.deadline == DURATION_INFINITE and q.lifespan == (0, 0)


def test_request_adapts_to_publishers():
    best_effort = QosProfile(reliability='best_effort')
    assert adapt_request_to_offers([]) == (QosProfile(), [])
    req, warn = adapt_request_to_offers([QosProfile(), QosProfile()])
    assert (req.reliability, req.durability, req.depth, warn) == ('reliable', 'volatile', 10, [])
    req, warn = adapt_request_to_offers([QosProfile(), best_effort])
    assert req.reliability == 'best_effort' and len(warn) == 1
    req, warn = adapt_request_to_offers([best_effort])
    assert req.reliability == 'best_effort' and warn == []
    req, warn = adapt_request_to_offers([LATCHED])
    assert (req.reliability, req.durability) == ('reliable', 'transient_local')
    req, warn = adapt_request_to_offers([LATCHED, QosProfile()])
    assert req.durability == 'volatile' and len(warn) == 1


def test_offer_adapts_to_recorded_publishers():
    offer, warn = adapt_offer_to_recorded_offers([LATCHED, LATCHED])
    assert offer.durability == 'transient_local' and offer.reliability == 'reliable'
    assert (offer.history, offer.depth, warn) == ('keep_last', 10, [])
    offer, warn = adapt_offer_to_recorded_offers([LATCHED, QosProfile()])
    assert offer == QosProfile() and len(warn) == 1
    assert adapt_offer_to_recorded_offers([]) == (QosProfile(), [])
