<?xml version="1.0" encoding="UTF-8"?>
<!-- balancer's DDS Security governance (OMG DDS Security 1.1, 9.4.1.2), the same for every
     participant of a fleet. scripts/make-keystore narrows the domain range if asked and signs it
     with the permissions CA (governance.p7s); a participant reads only the signed file.
     Topics: dds_idl/include/balancer/dds/dds.hpp. A topic that no rule matches cannot be created
     at all while security is on, so a new topic needs a rule here (and grants in the
     permissions of scripts/make-keystore). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>230</max></id_range>
      </domains>
      <!-- a participant without a certificate of the fleet's identity CA is not talked to -->
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <!-- and one with a certificate needs a grant in permissions signed by the permissions CA -->
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <!-- the first rule whose expression (fnmatch; * also matches /) names the topic applies.
             Every submessage encrypted, with a MAC per receiver (origin authentication): a
             reader holds the writer's key, and without it a robot that reads the operator's
             commands could forge them towards the other robots. -->
        <topic_rule>
          <topic_expression>rt/balancer/command</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT_WITH_ORIGIN_AUTHENTICATION</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
        <!-- rt/balancer/state, rt/balancer/diagnostics, rt/balancer/events -->
        <topic_rule>
          <topic_expression>rt/balancer/*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT_WITH_ORIGIN_AUTHENTICATION</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
